r"""The levels of :func:`~chatter_gym.orbits.orbit`: Newton at N RK4 steps per shooting interval, then
at 2N, ... until the quantities converge (Richardson).

Each level ends in ONE kernel call at the orbit (:func:`close_level`): the metrics, a fresh
finite-difference Jacobian (the next level's Newton starts from it, and the multipliers are those of
the finest level's) and the residual the next level starts from. The next level's first Newton point
is closed at once where its Newton step is predicted below the tolerance (:func:`next_level`).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import FirstOrderSMC
from ..sim.controllers import stretch_order
from ._compiled.extrapolation import guarded
from ._compiled.quantities import QUANTITIES
from ._shooting import (NOISE_FLOOR, LoopFlow, NewtonFailed, fd_jacobian, fd_points, newton_orbit, newton_step,
                        residual, scales)


#: |q_2N - q_N| / divisor is the error estimate of q_2N, 2^p - 1 for the levels' order p: 15 for the
#: relay (FOSMC), whose levels converge as h^4 (successive ratios 15-18); 3 for |sigma|^rho with a
#: stretch of order m <= 4 (STA and PFSM at rho = 1/2, 1/3, 2/3, 3/4), whose levels converge at
#: order ~2.5 only (ratios 4-8, tested; 1/15 of a difference understated the error ~3.5 times);
#: 1 for m >= 5 (rho = 0.4, 0.6, ...), order ~1 (docs/simulation.md, "Order for other rho").
RELAY_DIVISOR, POWER_DIVISOR, FIRST_ORDER_DIVISOR = 15.0, 3.0, 1.0


def error_divisor(controller) -> float:
    """The divisor of the levels' error estimate for ``controller`` (see :data:`POWER_DIVISOR`)."""
    if isinstance(controller, FirstOrderSMC):
        return RELAY_DIVISOR
    return POWER_DIVISOR if stretch_order(controller.rho) <= 4 else FIRST_ORDER_DIVISOR


#: A first level that fails is retried with twice the steps, up to this many per shooting interval.
COARSE_RETRY = 256


def orbit_metrics(flow: LoopFlow, z, T: float, mode: int, steps_per_period: int) -> dict:
    """Kernel-measured metrics over whole periods of the orbit through ``(z, mode)``: three periods from
    a mid-arc point hold the up markers that the power (two periods) and the first harmonic (the
    second to the third marker, projected on the period before) need."""
    return level_metrics(flow.advance(np.asarray(z)[None], [mode], 3 * T, 3 * steps_per_period, measure=True).metrics, 0)


def relative_change(q: dict, ref: dict) -> dict:
    """|q - ref| / |ref| for each of :data:`QUANTITIES`."""
    return {k: abs(q[k] - ref[k]) / max(abs(ref[k]), 1e-300) for k in QUANTITIES}


#: the factor on the step-doubling estimate where the divisor's order is the levels' own (as
#: :data:`._compiled.phase_lock.SAFETY`): |q_2N - q_N| / (2^p - 1) is the finer level's error exactly where that
#: error is a pure h^p, and no bound: relays (p = 4) against their closed form exceed it by up to a few times on random
#: loops (studies/orbits/README.md). STA and PFSM with a stretch of order <= 4 take p = 2 for an
#: order of ~2.5 (POWER_DIVISOR), a margin of its own: 1 there.
SAFETY = 2.0


def doubling_safety(divisor: float) -> float:
    """The factor on :func:`step_doubling_error`'s estimate for ``divisor`` (:data:`SAFETY`)."""
    return 1.0 if divisor == POWER_DIVISOR else SAFETY


#: levels before the estimate is trusted: two differences, so that a near coincidence of the first
#: two levels shows (case 39 of that sweep, at two levels: 9.4 times the doubled estimate)
MIN_LEVELS = 3


def converged(err: dict, history: list, rtol: float) -> bool:
    """Whether the levels ``history`` stop with the estimate ``err``: below rtol for every quantity,
    from :data:`MIN_LEVELS` levels on."""
    return max(err.values()) <= rtol and len(history) >= MIN_LEVELS


def step_doubling_error(history: list, divisor: float) -> dict:
    """The error estimate of the last of the levels' quantities ``history`` (coarse to fine, at least
    two), relative: their last difference over ``divisor`` (:func:`error_divisor`, 2^p - 1 for order p),
    guarded by the difference before it where there is one, times :func:`doubling_safety`, as the
    locked levels' table (:func:`._compiled.extrapolation.guarded` with no term eliminated): a difference that
    shrank by much more than 2^p is taken for a near coincidence (a first harmonic 25 times further
    off than its difference over 15 said), one that shrank by less for a level not yet converging."""
    rows = np.array([[h[k] for k in QUANTITIES] for h in history])
    value, err = guarded(rows, np.zeros(0), math.log2(divisor + 1.0), doubling_safety(divisor))
    return {k: float(e / max(abs(v), 1e-300)) for k, v, e in zip(QUANTITIES, value, err)}


def level_metrics(m: dict, i: int) -> dict:
    f = float(m["frequency"][i])
    return {"period": 2 * math.pi / f if f > 0 else math.nan, "amplitude": float(m["amplitude"][i]),
            "power": float(m["power"][i]), "first_harmonic": float(m["first_harmonic"][i]),
            "half_peak_to_peak": float(m["half_peak_to_peak"][i])}


@dataclass(frozen=True)
class LevelEnd:
    """What one kernel call gives at a point of a level (see :func:`_close_level`)."""

    metrics: dict
    t_up: float       # time of the first up marker after the point (NaN if not found)
    start: tuple      # (G, end_mode_ok) at the point, N steps per interval
    jacobian: np.ndarray
    next_start: tuple  # (G, end_mode_ok) at the point, 2N steps per interval


def close_level(flow: LoopFlow, z, T: float, mode: int, N: int, sym: bool, fd_step: float) -> LevelEnd:
    """ONE kernel call at a point ``(z, T)`` of the level with N steps per shooting interval: the
    metrics (:func:`orbit_metrics`), the finite-difference Jacobian at N (whose first row is the
    residual at the point; the next level's Newton starts from it, and the multipliers are taken from
    the finest level's) and the residual at 2N that the next level starts from."""
    d = flow.d
    spp = 2 * N if sym else N
    P, h = fd_points(flow, z, T, fd_step)
    k = P.shape[0]
    pts = np.vstack([z, P[:, :d], z])
    dur = np.concatenate([[3 * T], P[:, -1] / 2 if sym else P[:, -1], [T / 2 if sym else T]])
    steps = np.concatenate([[3 * spp], np.full(k, N), [2 * N]])
    measure = np.zeros(k + 2, dtype=bool)
    measure[0] = True
    out = flow.advance(pts, np.full(k + 2, mode), dur, steps, measure=measure)
    if out.diverged.any():
        raise NewtonFailed("the loop diverged on the orbit")
    G = out.z[1:] + pts[1:] if sym else out.z[1:] - pts[1:]
    ok = out.modes[1:] == (-mode if sym else mode)
    # the measure row's third up marker is the first one plus two periods (the run is periodic on its grid)
    t_up = float(out.last_up_marker[0] - 2 * T)
    return LevelEnd(level_metrics(out.metrics, 0), t_up if 0 < t_up < T else math.nan, (G[0], bool(ok[0])),
                     fd_jacobian(G[:k], h), (G[-1], bool(ok[-1])))


def next_level(flow: LoopFlow, z, T: float, mode: int, N: int, sym: bool, tol: float, fd_step: float,
                prev: LevelEnd, curvature: float):
    """Newton at N steps per interval from the orbit of the level with N/2, whose Jacobian (fresh, at
    that orbit) and residual at N it carries. Returns ``(z, T, iterations, level_end, curvature)``.

    The level moves the orbit by the discretisation error only: the first step s1 is small and the
    next one, from a Jacobian at that distance, is s2 ~ c s1^2. Where that is predicted below ``tol``
    (``curvature`` c from the level before; 0 at the first), the point after s1 is closed at once
    (:func:`_close_level`, one call) and kept if s2 is below ``tol``. Elsewhere (near a fold, where the
    level moves the orbit ~1/(1 - lambda) times more, c ~ 100) Newton runs on single residuals first
    and closes the converged point, which costs fewer kernel steps than a close that is not kept."""
    G, ok = prev.next_start
    sc = scales(flow, z, T)
    step = newton_step(flow, prev.jacobian, G, z, T, sc)
    s1 = float(np.max(np.abs(step) / sc))
    z, T = z + step[:-1], T + step[-1]
    if not np.all(np.isfinite(z)):
        raise NewtonFailed("Newton diverged")
    if curvature * s1 * s1 <= tol:
        size, end = s1, None
        for trial in (1, 2):
            end = close_level(flow, z, T, mode, N, sym, fd_step)
            (G, ok), sc = end.start, scales(flow, z, T)
            step = newton_step(flow, end.jacobian, G, z, T, sc)
            new = float(np.max(np.abs(step) / sc))
            if trial == 1:
                curvature = new / max(s1 * s1, 1e-300)
            if ok and (new <= tol or (new <= NOISE_FLOOR and new > 0.5 * size)):
                return z, T, trial, end, curvature
            z, T, size = z + step[:-1], T + step[-1], new
        start, J = None, end.jacobian
    else:
        start, J = residual(flow, z, T, mode, N, sym), prev.jacobian
        sc = scales(flow, z, T)
        curvature = float(np.max(np.abs(newton_step(flow, J, start[0], z, T, sc)) / sc)) / max(s1 * s1, 1e-300)
    z, T, _, iters = newton_orbit(flow, z, T, mode, N, sym, tol=tol, eps=fd_step, jacobian=J, start=start)
    return z, T, iters + 1, close_level(flow, z, T, mode, N, sym, fd_step), curvature


def depends_on_grid_phase(controller) -> bool:
    """Whether the discrete orbit depends on where the step grid starts on it beyond the step doubling's
    estimate: for |sigma|^rho (STA, PFSM), whose steps after an event lose order with the event's
    position in its step (docs/orbits.md, "The grid phase"); not for the relay (clean h^4)."""
    return not isinstance(controller, FirstOrderSMC)


def phase_spread(flow: LoopFlow, z, T: float, mode: int, N: int, sym: bool, tol: float, fd_step: float,
                 end: LevelEnd) -> dict:
    """Relative change of each quantity when the orbit is solved again at the same N with the step grid
    shifted by half a step along it (from the point half a step on, the level's Jacobian as chord):
    the part of the discretisation error that depends on the grid's phase, which the step doubling
    from one phase does not see."""
    h = T / (2 * N if sym else N)
    zs = flow.advance(np.asarray(z)[None], [mode], 0.5 * h, 1).z[0]
    zs, Ts, _, _ = newton_orbit(flow, zs, T, mode, N, sym, tol=tol, eps=fd_step, jacobian=end.jacobian)
    return relative_change(orbit_metrics(flow, zs, Ts, mode, 2 * N if sym else N), end.metrics)


def converge(flow: LoopFlow, z, T: float, mode: int, N: int, sym: bool, rtol: float, max_steps: int,
              fd_step: float):
    """Step doubling from N steps per shooting interval until every quantity moves by < divisor rtol
    (:func:`error_divisor` of the flow's controller) and, for STA and PFSM, by less than rtol under
    a shift of the step grid (:func:`phase_spread`), each level's Newton starting from the level
    before (it moves the orbit by the discretisation error only) with its fresh Jacobian. Returns
    ``(z, T, N, level_end, error, iterations)``."""
    z0, T0 = z, T
    divisor = error_divisor(flow.controller)
    probe = depends_on_grid_phase(flow.controller)
    # Newton to well below rtol at each level, so that the levels differ by the discretisation only
    tol = min(max(1e-3 * rtol, 1e-13), 1e-9)
    while True:
        try:
            z, T, _, iters = newton_orbit(flow, z, T, mode, N, sym, tol=tol, eps=fd_step)
            break
        except NewtonFailed:
            if 2 * N > min(COARSE_RETRY, max_steps):
                raise
            z, T, N = z0, T0, 2 * N  # a coarse first level may be too coarse for a stiff loop
    end, curvature = close_level(flow, z, T, mode, N, sym, fd_step), 0.0
    history = [end.metrics]
    while True:
        N *= 2
        z, T, iters, end, curvature = next_level(flow, z, T, mode, N, sym, tol, fd_step, end, curvature)
        history.append(end.metrics)
        err = step_doubling_error(history, divisor)
        last = 2 * N > max_steps
        if converged(err, history, rtol) or last:
            if probe:  # only where the step doubling is done: the probe costs a level's Newton
                spread = phase_spread(flow, z, T, mode, N, sym, tol, fd_step, end)
                err = {k: max(err[k], spread[k]) for k in QUANTITIES}
            if converged(err, history, rtol) or last:
                return z, T, N, end, err, iters
