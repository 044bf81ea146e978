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

import numpy as np

from ..params import FirstOrderSMC, Loop
from .flow import LoopFlow
from .results import OrbitResult
from .shooting import (DEFAULT_FD_STEP, NewtonFailed, default_symmetric, floquet, guess_from_hb,
                       guess_from_simulation, newton_orbit, shoot)

__all__ = ["orbit", "orbit_metrics", "marker_level", "QUANTITIES", "NewtonFailed"]

QUANTITIES = ("period", "amplitude", "power", "first_harmonic")
#: A first level that fails is retried with twice the steps, up to this many per shooting interval.
COARSE_RETRY = 256
#: The simulation guess tried first: windows of 5 periods agreeing to 1e-3 (Newton needs no more
#: where the orbit attracts; the default, 20 periods to 1e-4, is the fallback).
LOOSE_GUESS = {"periods": 5, "rtol": 1e-3}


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


def _measure_and_residual(flow: LoopFlow, z, T: float, mode: int, N: int, sym: bool):
    """:func:`orbit_metrics` at N steps per shooting interval and, in the same kernel call, the residual
    that Newton starts from at 2N: ``(metrics, (G, end_mode_ok))``."""
    spp = 2 * N if sym else N
    out = flow.advance(np.vstack([z, z]), [mode, mode], [3 * T, T / 2 if sym else T], [3 * spp, 2 * N],
                       measure=True)
    if out.diverged.any():
        raise NewtonFailed("the loop diverged on the orbit")
    G = out.z[1] + z if sym else out.z[1] - z
    return _metrics(out.metrics, 0), (G, bool(out.modes[1] == (-mode if sym else mode)))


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
    x = (times - times[0]) / (times[0] - times[1])  # 0, -1, -2
    g = flow.sigma(states) - level
    c = np.polyfit(x, g, 2)
    lin = -g[0] / (g[0] - g[1])
    roots = [r.real for r in np.roots(c) if abs(r.imag) <= 1e-12 * max(1.0, abs(r.real))] or [lin]
    r = min(roots, key=lambda v: abs(v - lin))
    w = np.array([np.prod([(r - x[m]) / (x[k] - x[m]) for m in range(3) if m != k]) for k in range(3)])
    return w @ states, float(times[0] + r * (times[0] - times[1]))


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
        o = _solve(*args, *guess_from_simulation(loop, controller, flow, x0=x0, **LOOSE_GUESS))
        if o.stable:
            return o
    except NewtonFailed:
        pass
    return _solve(*args, *guess_from_simulation(loop, controller, flow, x0=x0))


def _solve(loop, controller, flow: LoopFlow, sym: bool, steps: int, rtol: float, max_steps: int, fd_step: float,
           z, T: float, mode: int) -> OrbitResult:
    """:func:`orbit` from the first guess ``(z, T, mode)``."""
    z, T, N, q, err, iters = _converge(flow, z, T, mode, steps, sym, rtol, max_steps, fd_step)
    spp = 2 * N if sym else N
    # the trajectory (for plots and the section's first guess) in a run of its own: recording every step
    # keeps the kernel from merging the two steps around an STA switch, which moves the metrics by ~1e-7
    rec = flow.advance(z[None], [mode], T, spp, record_every=1).metrics["record"][0]
    rec = rec[np.isfinite(rec[:, 0])]
    q["trajectory"] = {"t": rec[:, 0], "sigma": rec[:, 1], "u": rec[:, 2], "ubar": rec[:, 3]}
    t1 = _section_guess(flow, q["trajectory"])
    runs = _section_runs(t1, T, spp) if math.isfinite(t1) else (np.zeros(0), 16)
    # the multipliers need the Jacobian itself (not the quasi-Newton one) at the orbit and the finest
    # step; the section runs go in the same kernel call
    _, J, _, ends = shoot(flow, z, T, mode, N, sym, fd_step, extra=runs)
    lam, half = floquet(J, sym)
    sec, t_sec = _section_state(flow, runs[0], ends) if math.isfinite(t1) else (None, math.nan)
    return OrbitResult(loop=loop, controller=controller, period=T, amplitude=q["amplitude"], power=q["power"],
                       first_harmonic=q["first_harmonic"], multipliers=tuple(complex(x) for x in lam),
                       half_period_multipliers=tuple(complex(x) for x in half), symmetric=sym,
                       state=tuple(z), mode=int(mode), section_state=None if sec is None else tuple(sec),
                       section_time=t_sec, steps=N, error=err, newton_iterations=iters,
                       measured_period=q["period"], trajectory=q["trajectory"])


def _converge(flow: LoopFlow, z, T: float, mode: int, N: int, sym: bool, rtol: float, max_steps: int,
              fd_step: float):
    """Step doubling from N steps per shooting interval until every quantity moves by < 15 rtol, the
    Jacobian carried from level to level (each level moves the orbit by the discretisation error
    only). Returns ``(z, T, N, metrics, error, iterations)``."""
    prev = J = start = None
    z0, T0 = z, T
    # Newton to well below rtol at each level, so that the levels differ by the discretisation only
    tol = min(max(1e-3 * rtol, 1e-13), 1e-9)
    while True:
        try:
            z, T, J, iters = newton_orbit(flow, z, T, mode, N, sym, tol=tol, eps=fd_step, jacobian=J, start=start)
        except NewtonFailed:
            if prev is not None or 2 * N > min(COARSE_RETRY, max_steps):
                raise
            z, T, N = z0, T0, 2 * N  # a coarse first level may be too coarse for a stiff loop
            continue
        q, start = _measure_and_residual(flow, z, T, mode, N, sym)
        if prev is not None:
            err = {k: abs(q[k] - prev[k]) / 15.0 / max(abs(q[k]), 1e-300) for k in QUANTITIES}
            if max(err.values()) <= rtol or 2 * N > max_steps:
                return z, T, N, q, err, iters
        prev = q
        N *= 2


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

