r""":func:`orbit`: one periodic chattering orbit of the nominal loop, converged in the step size.

The orbit is solved by shooting (:mod:`chatter_gym.orbits.shooting`) at ``steps`` RK4 steps per
shooting interval, then again with the steps doubled, until every reported quantity (period,
amplitude :math:`\sup|\sigma|`, power :math:`\langle\dot\sigma^2\rangle`, first harmonic) moves by less than
``15 * rtol`` relative: RK4 is 4th order, so the error of the finer one is the difference over 15
(Richardson), and that estimate is reported as ``error``.

Work per orbit. Newton is a quasi-Newton (:func:`~chatter_gym.orbits.shooting.newton_orbit`): one
finite-difference Jacobian at the first guess, Broyden updates after it, and the same Jacobian
carried to the finer levels (each moves the orbit by the discretisation error only). The metrics of
a level and the residual that the next level starts from share one kernel call; so do the final
Jacobian (the multipliers need the Jacobian itself, at the converged orbit and the finest step) and
the runs that locate the section state. The first level is coarse (64 steps per interval by
default), and a first level where Newton fails is retried with twice the steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import FirstOrderSMC, Loop
from .flow import LoopFlow
from .results import OrbitResult
from .shooting import (DEFAULT_FD_STEP, NOISE_FLOOR, NewtonFailed, _newton_step, _scales, default_symmetric,
                       fd_jacobian, fd_points, floquet, guess_from_hb, guess_from_simulation, newton_orbit,
                       residual)

__all__ = ["orbit", "orbit_metrics", "marker_level", "QUANTITIES", "NewtonFailed"]

QUANTITIES = ("period", "amplitude", "power", "first_harmonic")
#: A first level that fails is retried with twice the steps, up to this many per shooting interval.
COARSE_RETRY = 256
#: The simulation guess tried first: windows of 5 periods agreeing to 1e-3 (Newton needs no more
#: where the orbit attracts; the default, 20 periods to 1e-4, is the fallback).
LOOSE_GUESS = {"periods": 5, "rtol": 1e-3}
#: Its resolution for the relay (FOSMC): a quarter of the default, 50 steps per estimated period.
#: RK4's error there (~1e-5) is far below what Newton needs, and the run is most of the orbit's work
#: where the orbit attracts slowly. Not for STA or PFSM: their discrete orbit depends at 1e-7 to
#: 1e-6 on where the step grid starts on it (docs/orbits.md, Limits), so a guess from a coarser run
#: lands Newton on another phase of the orbit and moves the results by that much.
RELAY_GUESS_STEPS_PER_PERIOD = 50


def orbit_metrics(flow: LoopFlow, z, T: float, mode: int, steps_per_period: int) -> dict:
    """Kernel-measured metrics over whole periods of the orbit through ``(z, mode)``: three periods from
    a mid-arc point hold the up markers that the power (two periods) and the first harmonic (the
    second to the third marker, projected on the period before) need."""
    return _metrics(flow.advance(z[None], [mode], 3 * T, 3 * steps_per_period, measure=True).metrics, 0)


def _metrics(m: dict, i: int) -> dict:
    f = float(m["frequency"][i])
    return {"period": 2 * math.pi / f if f > 0 else math.nan, "amplitude": float(m["amplitude"][i]),
            "power": float(m["power"][i]), "first_harmonic": float(m["first_harmonic"][i]),
            "half_peak_to_peak": float(m["half_peak_to_peak"][i])}


@dataclass(frozen=True)
class _LevelEnd:
    """What one kernel call gives at a point of a level (see :func:`_close_level`)."""

    metrics: dict
    t_up: float       # time of the first up marker after the point (NaN if not found)
    start: tuple      # (G, end_mode_ok) at the point, N steps per interval
    jacobian: np.ndarray
    next_start: tuple  # (G, end_mode_ok) at the point, 2N steps per interval


def _close_level(flow: LoopFlow, z, T: float, mode: int, N: int, sym: bool, fd_step: float) -> _LevelEnd:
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
    return _LevelEnd(_metrics(out.metrics, 0), t_up if 0 < t_up < T else math.nan, (G[0], bool(ok[0])),
                     fd_jacobian(G[:k], h), (G[-1], bool(ok[-1])))


def _next_level(flow: LoopFlow, z, T: float, mode: int, N: int, sym: bool, tol: float, fd_step: float,
                prev: _LevelEnd, curvature: float):
    """Newton at N steps per interval from the orbit of the level with N/2, whose Jacobian (fresh, at
    that orbit) and residual at N it carries. Returns ``(z, T, iterations, level_end, curvature)``.

    The level moves the orbit by the discretisation error only: the first step s1 is small and the
    next one, from a Jacobian at that distance, is s2 ~ c s1^2. Where that is predicted below ``tol``
    (``curvature`` c from the level before; 0 at the first), the point after s1 is closed at once
    (:func:`_close_level`, one call) and kept if s2 is below ``tol``. Elsewhere (near a fold, where the
    level moves the orbit ~1/(1 - lambda) times more, c ~ 100) Newton runs on single residuals first
    and closes the converged point, which costs fewer kernel steps than a close that is not kept."""
    G, ok = prev.next_start
    sc = _scales(flow, z, T)
    step = _newton_step(flow, prev.jacobian, G, z, T, sc)
    s1 = float(np.max(np.abs(step) / sc))
    z, T = z + step[:-1], T + step[-1]
    if not np.all(np.isfinite(z)):
        raise NewtonFailed("Newton diverged")
    if curvature * s1 * s1 <= tol:
        size, end = s1, None
        for trial in (1, 2):
            end = _close_level(flow, z, T, mode, N, sym, fd_step)
            (G, ok), sc = end.start, _scales(flow, z, T)
            step = _newton_step(flow, end.jacobian, G, z, T, sc)
            new = float(np.max(np.abs(step) / sc))
            if trial == 1:
                curvature = new / max(s1 * s1, 1e-300)
            if ok and (new <= tol or (new <= NOISE_FLOOR and new > 0.5 * size)):
                return z, T, trial, end, curvature
            z, T, size = z + step[:-1], T + step[-1], new
        start, J = None, end.jacobian
    else:
        start, J = residual(flow, z, T, mode, N, sym), prev.jacobian
        sc = _scales(flow, z, T)
        curvature = float(np.max(np.abs(_newton_step(flow, J, start[0], z, T, sc)) / sc)) / max(s1 * s1, 1e-300)
    z, T, _, iters = newton_orbit(flow, z, T, mode, N, sym, tol=tol, eps=fd_step, jacobian=J, start=start)
    return z, T, iters + 1, _close_level(flow, z, T, mode, N, sym, fd_step), curvature


def marker_level(controller) -> float:
    """Value of sigma at the up marker (the switch into mode +1): +b for a relay with hysteresis, +eps
    at the edge of a boundary layer, 0 for the ideal switches of the relay, STA and PFSM."""
    if isinstance(controller, FirstOrderSMC):
        return controller.hysteresis + controller.boundary_layer
    return 0.0


def _section_guess(flow: LoopFlow, trajectory: dict) -> float:
    """Time of the first rise of sigma through the marker level on the recorded period: the root of
    the cubic through four recorded points around the crossing (error ~h^4), NaN if there is none."""
    level = marker_level(flow.controller)
    t, s = trajectory["t"] - trajectory["t"][0], trajectory["sigma"] - level
    up = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    if up.size == 0:
        return math.nan
    k = int(up[0])
    j = min(max(k - 1, 0), len(t) - 4)
    c = np.polyfit(t[j:j + 4] - t[k], s[j:j + 4], 3)
    r = [x.real for x in np.roots(c) if abs(x.imag) < 1e-12 and -1e-9 <= x.real <= t[k + 1] - t[k] + 1e-9]
    return t[k] + (min(r) if r else -s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k]))


def _section_runs(t1: float, T: float, steps_per_period: int):
    """Three runs ending just before the guessed crossing ``t1``, at ``t1 - k delta`` with delta a
    thousandth of a step (far beyond the guess's error, ~1e-5 of a step): sigma(phi_t(z)) is smooth
    in t up to the switch at its root, so the quadratic through them extrapolates to it to ~delta^3."""
    delta = 1e-3 * T / steps_per_period
    times = t1 - delta * np.arange(1.0, 4.0)
    return times, max(16, int(round(steps_per_period * t1 / T)))


def _section_state(flow: LoopFlow, times: np.ndarray, states: np.ndarray):
    """The crossing of the marker level from the three runs of :func:`_section_runs`: the root of
    the quadratic through their sigma - level, and the state interpolated there (Lagrange)."""
    level = marker_level(flow.controller)
    g0, g1, g2 = flow.sigma(states) - level  # at x = 0, -1, -2 (x: time in units of the runs' spacing)
    c = 0.5 * (g0 - 2 * g1 + g2)  # g(x) = c x^2 + b x + g0 through the three points
    b = g0 - g1 + c
    lin = -g0 / (g0 - g1)
    disc = b * b - 4 * c * g0
    r = lin
    if c != 0 and disc >= 0:
        q = -0.5 * (b + math.copysign(math.sqrt(disc), b))
        roots = [x for x in (q / c, g0 / q if q != 0 else math.nan) if math.isfinite(x)]
        r = min(roots, key=lambda v: abs(v - lin), default=lin)
    w = np.array([0.5 * (r + 1) * (r + 2), -r * (r + 2), 0.5 * r * (r + 1)])
    return w @ states, float(times[0] + r * (times[0] - times[1]))


class _Recording:
    """One period of the orbit, recorded at every step, run when ``OrbitResult.trajectory`` is first
    read (plots): recording keeps the kernel from merging the two steps around an STA switch (which
    moves the metrics by ~1e-7), so it is a run of its own, and most callers never read it."""

    def __init__(self, flow: LoopFlow, z, mode: int, T: float, steps_per_period: int):
        self.flow, self.z, self.mode, self.T, self.spp = flow, np.array(z), int(mode), float(T), int(steps_per_period)

    def __call__(self) -> dict:
        rec = self.flow.advance(self.z[None], [self.mode], self.T, self.spp, record_every=1).metrics["record"][0]
        rec = rec[np.isfinite(rec[:, 0])]
        return {"t": rec[:, 0], "sigma": rec[:, 1], "u": rec[:, 2], "ubar": rec[:, 3]}


def orbit(loop: Loop, controller, *, guess=None, symmetric: bool | None = None, steps: int = 64,
          rtol: float = 1e-10, max_steps: int = 1 << 15, x0: float = 1.0,
          fd_step: float = DEFAULT_FD_STEP) -> OrbitResult:
    r"""The periodic chattering orbit of the nominal loop ``loop`` under ``controller``.

    Parameters
    ----------
    guess : where Newton starts. ``None``: a simulation from ``x0`` (finds the stable orbit the
        loop settles on: first a short one, :data:`LOOSE_GUESS`, then a settled one if Newton fails
        from it or finds an unstable orbit); a :class:`~chatter_gym.hb.PeriodicSolution` (HB's quasi-linear motion,
        also for unstable orbits); an :class:`OrbitResult`; or ``(z, T, mode)``.
    symmetric : shoot over half the period with :math:`z(t+T/2) = -z(t)` (default: yes, the loop
        without disturbance is odd; ``False`` for orbits that break the symmetry).
    steps : initial RK4 steps per shooting interval, doubled until the quantities converge to ``rtol``
        (64: about 4e-6 relative on the paper-000 orbits, so two or three levels reach 1e-6 and five
        or six 1e-10).
    """
    flow = LoopFlow(loop, controller)
    sym = default_symmetric(flow) if symmetric is None else bool(symmetric)
    if int(steps) < 16 or int(max_steps) < int(steps):
        raise ValueError(f"steps must be >= 16 and <= max_steps, got steps={steps!r}, max_steps={max_steps!r}")
    args = (loop, controller, flow, sym, int(steps), rtol, int(max_steps), fd_step)
    if guess is not None:
        return _solve(*args, *_initial(flow, guess))
    # the stable orbit the loop settles on: a short simulation is guess enough, unless Newton then
    # fails or lands on an unstable orbit (near a fold both are close), and then a settled one is
    try:
        loose = dict(LOOSE_GUESS)
        if isinstance(controller, FirstOrderSMC):
            loose["steps_per_period"] = RELAY_GUESS_STEPS_PER_PERIOD
        o = _solve(*args, *guess_from_simulation(loop, controller, flow, x0=x0, **loose))
        if o.stable:
            return o
    except NewtonFailed:
        pass
    return _solve(*args, *guess_from_simulation(loop, controller, flow, x0=x0))


def _solve(loop, controller, flow: LoopFlow, sym: bool, steps: int, rtol: float, max_steps: int, fd_step: float,
           z, T: float, mode: int) -> OrbitResult:
    """:func:`orbit` from the first guess ``(z, T, mode)``."""
    z, T, N, end, err, iters = _converge(flow, z, T, mode, steps, sym, rtol, max_steps, fd_step)
    q = end.metrics
    spp = 2 * N if sym else N
    recording = _Recording(flow, z, mode, T, spp)
    t1 = end.t_up
    if flow._layer or not math.isfinite(t1):  # a boundary layer's marker is not the kernel's switch
        recording = recording()
        t1 = _section_guess(flow, recording)
    sec, t_sec = None, math.nan
    if math.isfinite(t1):
        times, n = _section_runs(t1, T, spp)
        ends = flow.advance(np.tile(z, (3, 1)), np.full(3, mode), times, n)
        if ends.diverged.any():
            raise NewtonFailed("the loop diverged on the orbit")
        sec, t_sec = _section_state(flow, times, ends.z)
    # the multipliers: the finite-difference Jacobian itself (not a quasi-Newton one) at the orbit
    # and the finest step, from the level's last kernel call
    lam, half = floquet(end.jacobian, sym)
    return OrbitResult(loop=loop, controller=controller, period=T, amplitude=q["amplitude"], power=q["power"],
                       first_harmonic=q["first_harmonic"], multipliers=tuple(complex(x) for x in lam),
                       half_period_multipliers=tuple(complex(x) for x in half), symmetric=sym,
                       state=tuple(z), mode=int(mode), section_state=None if sec is None else tuple(sec),
                       section_time=t_sec, steps=N, error=err, newton_iterations=iters,
                       measured_period=q["period"], recording=recording)


def _converge(flow: LoopFlow, z, T: float, mode: int, N: int, sym: bool, rtol: float, max_steps: int,
              fd_step: float):
    """Step doubling from N steps per shooting interval until every quantity moves by < 15 rtol, each
    level's Newton starting from the level before (it moves the orbit by the discretisation error
    only) with its fresh Jacobian. Returns ``(z, T, N, level_end, error, iterations)``."""
    z0, T0 = z, T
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
    end, curvature = _close_level(flow, z, T, mode, N, sym, fd_step), 0.0
    while True:
        prev = end.metrics
        N *= 2
        z, T, iters, end, curvature = _next_level(flow, z, T, mode, N, sym, tol, fd_step, end, curvature)
        q = end.metrics
        err = {k: abs(q[k] - prev[k]) / 15.0 / max(abs(q[k]), 1e-300) for k in QUANTITIES}
        if max(err.values()) <= rtol or 2 * N > max_steps:
            return z, T, N, end, err, iters


def _initial(flow, guess):
    from ..hb.results import PeriodicSolution

    if isinstance(guess, PeriodicSolution):
        return guess_from_hb(flow, guess.amplitude, guess.frequency)
    if isinstance(guess, OrbitResult):
        return np.array(guess.state), guess.period, guess.mode
    try:
        z, T, mode = guess
        z = np.asarray(z, dtype=float).reshape(flow.d)
        return z, float(T), int(mode)
    except (TypeError, ValueError):
        raise ValueError("guess must be None, a PeriodicSolution, an OrbitResult or (z, T, mode) with "
                         f"z of length {flow.d}") from None

