r""":func:`orbit`: one periodic chattering orbit of the nominal loop, converged in the step size.

The orbit is solved by shooting (:mod:`chatter_gym.orbits.shooting`) at ``steps`` RK4 steps per
shooting interval, then again with the steps doubled, until every reported quantity (period,
amplitude :math:`\sup|\sigma|`, power :math:`\langle\dot\sigma^2\rangle`, first harmonic) moves by less than
``15 * rtol`` relative: RK4 is 4th order, so the error of the finer one is the difference over 15
(Richardson), and that estimate is reported as ``error``.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import FirstOrderSMC, Loop
from .flow import LoopFlow
from .results import OrbitResult
from .shooting import (DEFAULT_FD_STEP, NewtonFailed, default_symmetric, floquet, guess_from_hb,
                       guess_from_simulation, newton_orbit)

__all__ = ["orbit", "orbit_metrics", "marker_level", "QUANTITIES", "NewtonFailed"]

QUANTITIES = ("period", "amplitude", "power", "first_harmonic")


def orbit_metrics(flow: LoopFlow, z, T: float, mode: int, steps_per_period: int) -> dict:
    """Kernel-measured metrics over whole periods of the orbit through ``(z, mode)``: three periods from
    a mid-arc point hold the up markers that the power (two periods) and the first harmonic (the
    second to the third marker, projected on the period before) need."""
    out = flow.advance(z[None], [mode], 3 * T, 3 * steps_per_period, measure=True)
    m = out.metrics
    res = {"period": 2 * math.pi / float(m["frequency"][0]) if m["frequency"][0] > 0 else math.nan,
           "amplitude": float(m["amplitude"][0]), "power": float(m["power"][0]),
           "first_harmonic": float(m["first_harmonic"][0]),
           "half_peak_to_peak": float(m["half_peak_to_peak"][0])}
    return res


def marker_level(controller) -> float:
    """Value of sigma at the up marker (the switch into mode +1): +b for a relay with hysteresis, +eps
    at the edge of a boundary layer, 0 for the ideal switches of the relay, STA and PFSM."""
    if isinstance(controller, FirstOrderSMC):
        return controller.hysteresis + controller.boundary_layer
    return 0.0


def _section_state(flow: LoopFlow, z, T: float, mode: int, steps_per_period: int, trajectory: dict):
    """The orbit's state where sigma rises through the marker level: the crossing on the recorded
    period, refined by the secant method on sigma(phi_t(z)) - level (kernel runs ending at t)."""
    level = marker_level(flow.controller)
    t, s = trajectory["t"] - trajectory["t"][0], trajectory["sigma"] - level
    up = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    if up.size == 0:
        return None, math.nan

    def run(tt):
        out = flow.advance(z[None], [mode], tt, max(16, int(round(steps_per_period * tt / T))))
        return out.z[0], float(flow.sigma(out.z[0])) - level

    k = int(up[0])
    # first guess: the root of the cubic through four recorded points around the crossing (error ~h^4)
    j = min(max(k - 1, 0), len(t) - 4)
    c = np.polyfit(t[j:j + 4] - t[k], s[j:j + 4], 3)
    r = [x.real for x in np.roots(c) if abs(x.imag) < 1e-12 and -1e-9 <= x.real <= t[k + 1] - t[k] + 1e-9]
    t1 = t[k] + (min(r) if r else -s[k] * (t[k + 1] - t[k]) / (s[k + 1] - s[k]))
    t0 = t1 - 1e-4 * (t[k + 1] - t[k])
    (_, g0), (x1, g1) = run(max(t0, 1e-9 * T)), run(t1)
    for _ in range(20):  # secant: sigma(phi_t(z)) is smooth in t up to the switch at its root
        if g1 == g0 or abs(g1) <= 1e-15 * max(abs(level), float(np.max(np.abs(s))), 1e-300):
            break
        t0, g0, t1 = t1, g1, t1 - g1 * (t1 - t0) / (g1 - g0)
        x1, g1 = run(t1)
        if abs(t1 - t0) <= 1e-14 * T:
            break
    return x1, t1


def orbit(loop: Loop, controller, *, guess=None, symmetric: bool | None = None, steps: int = 256,
          rtol: float = 1e-10, max_steps: int = 1 << 15, x0: float = 1.0,
          fd_step: float = DEFAULT_FD_STEP) -> OrbitResult:
    r"""The periodic chattering orbit of the nominal loop ``loop`` under ``controller``.

    Parameters
    ----------
    guess : where Newton starts. ``None``: a simulation from ``x0`` (finds the stable orbit the
        loop settles on); a :class:`~chatter_gym.hb.PeriodicSolution` (HB's quasi-linear motion,
        also for unstable orbits); an :class:`OrbitResult`; or ``(z, T, mode)``.
    symmetric : shoot over half the period with :math:`z(t+T/2) = -z(t)` (default: yes, the loop
        without disturbance is odd; ``False`` for orbits that break the symmetry).
    steps : initial RK4 steps per shooting interval, doubled until the quantities converge to ``rtol``.
    """
    flow = LoopFlow(loop, controller)
    sym = default_symmetric(flow) if symmetric is None else bool(symmetric)
    z, T, mode = _initial(flow, loop, controller, guess, x0)
    if int(steps) < 16 or int(max_steps) < int(steps):
        raise ValueError(f"steps must be >= 16 and <= max_steps, got steps={steps!r}, max_steps={max_steps!r}")
    N = int(steps)
    prev, J = None, None
    while True:
        z, T, J, iters = newton_orbit(flow, z, T, mode, N, sym, eps=fd_step, jacobian=J)
        spp = 2 * N if sym else N
        q = orbit_metrics(flow, z, T, mode, spp)
        if prev is not None:
            err = {k: abs(q[k] - prev[k]) / 15.0 / max(abs(q[k]), 1e-300) for k in QUANTITIES}
            if max(err.values()) <= rtol or 2 * N > max_steps:
                break
        prev = q
        N *= 2
    lam, half = floquet(J, sym)
    rec = flow.advance(z[None], [mode], T, spp, record_every=1).metrics["record"][0]
    rec = rec[np.isfinite(rec[:, 0])]
    q["trajectory"] = {"t": rec[:, 0], "sigma": rec[:, 1], "u": rec[:, 2], "ubar": rec[:, 3]}
    sec, t_sec = _section_state(flow, z, T, mode, spp, q["trajectory"])
    return OrbitResult(loop=loop, controller=controller, period=T, amplitude=q["amplitude"], power=q["power"],
                       first_harmonic=q["first_harmonic"], multipliers=tuple(complex(x) for x in lam),
                       half_period_multipliers=tuple(complex(x) for x in half), symmetric=sym,
                       state=tuple(z), mode=int(mode), section_state=None if sec is None else tuple(sec),
                       section_time=t_sec, steps=N, error=err, newton_iterations=iters,
                       measured_period=q["period"], trajectory=q["trajectory"])


def _initial(flow, loop, controller, guess, x0):
    from ..hb.results import PeriodicSolution

    if guess is None:
        return guess_from_simulation(loop, controller, flow, x0=x0)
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

