r""":func:`orbit`: one periodic chattering orbit of the nominal loop, converged in the step size.

The orbit is solved by shooting (:mod:`chatter_gym.orbits._shooting`) at ``steps`` RK4 steps per
shooting interval, then again with the steps doubled, until every reported quantity (period,
amplitude :math:`\sup|\sigma|`, power :math:`\langle\dot\sigma^2\rangle`, first harmonic) moves by less than
``divisor * rtol`` relative, and the difference over the divisor is reported as ``error``: 15 for the
relay, whose levels converge as RK4's :math:`h^4` (Richardson), 3 for super-twisting and PFSM, whose
levels converge at order ~2.5 only (:func:`~chatter_gym.orbits._levels.error_divisor`). For those two the
orbit is also solved again at the last level with the step grid shifted by half a step
(:func:`~chatter_gym.orbits._levels.phase_spread`): the part of the error that depends on where the grid
starts on the orbit, which the step doubling cannot see, counts too.

Work per orbit (kernel calls cost more than their steps here, so they are few). The first level is
a quasi-Newton (:func:`~chatter_gym.orbits._shooting.newton_orbit`: one finite-difference Jacobian at
the first guess, Broyden updates after it); it is coarse (64 steps per interval by default), and a
first level where Newton fails is retried with twice the steps. Each level ends in one call at its
orbit that gives the metrics, a fresh Jacobian and the next level's starting residual, and the next
level usually needs just that one call (:mod:`chatter_gym.orbits._levels`). The multipliers are the
finest level's Jacobian's. One more call locates the section state from the kernel's up marker; the
trajectory is recorded only when ``OrbitResult.trajectory`` is read.
"""

from __future__ import annotations

import math

import numpy as np

from ..params import FirstOrderSMC, Loop
from ._compiled.floquet import floquet
from ._compiled.orbit import compiled_orbit, compiled_steps
from ._compiled.section import marker_level, section_crossing
from ._levels import converge
from ._results import OrbitResult
from ._shooting import (DEFAULT_FD_STEP, LoopFlow, NewtonFailed, PeriodRecording, default_symmetric, guess_from_hb,
                        guess_from_simulation, state_guess)


#: The simulation guess tried first: windows of 5 periods agreeing to 1e-3 (Newton needs no more
#: where the orbit attracts; the default, 20 periods to 1e-4, is the fallback).
LOOSE_GUESS = {"periods": 5, "rtol": 1e-3}
#: Its resolution for the relay (FOSMC): a quarter of the default, 50 steps per estimated period.
#: RK4's error there (~1e-5) is far below what Newton needs, and the run is most of the orbit's work
#: where the orbit attracts slowly. Not for STA or PFSM: their discrete orbit depends at 1e-7 to
#: 1e-6 on where the step grid starts on it (docs/orbits.md, "Limits"), so a guess from a coarser run
#: lands Newton on another phase of the orbit and moves the results by that much.
RELAY_GUESS_STEPS_PER_PERIOD = 50
#: Where the simulation guess starts when ``x0`` is not given: sigma = 1.
DEFAULT_X0 = 1.0
METHODS = ("shooting", "exact", "compiled")
#: First level of shooting, in steps per shooting interval.
SHOOTING_STEPS = 64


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
    """The crossing of the marker level from the three runs of :func:`_section_runs`."""
    return section_crossing(flow.sigma(states) - marker_level(flow.controller), times, states)


def orbit(loop: Loop, controller, *, guess=None, symmetric: bool | None = None, steps: int | None = None,
          rtol: float = 1e-10, max_steps: int = 1 << 15, x0: float | None = None,
          fd_step: float = DEFAULT_FD_STEP, method: str = "shooting") -> OrbitResult:
    r"""The periodic chattering orbit of the nominal loop ``loop`` under ``controller``.

    Parameters
    ----------
    guess : where Newton starts. ``None``: a simulation from ``x0`` (default 1; finds the stable orbit the
        loop settles on: first a short one, :data:`LOOSE_GUESS`, then a settled one if Newton fails
        from it or finds an unstable orbit); a :class:`~chatter_gym.hb.PeriodicSolution` (HB's quasi-linear motion,
        also for unstable orbits); an :class:`OrbitResult`; or ``(z, T, mode)``.
    symmetric : shoot over half the period with :math:`z(t+T/2) = -z(t)` (default: yes, the loop
        without disturbance is odd; ``False`` for orbits that break the symmetry).
    steps : initial RK4 steps per shooting interval, doubled until the quantities converge to ``rtol``
        (default :data:`SHOOTING_STEPS` = 64: about 4e-6 relative on the paper-000 orbits, so two or
        three levels reach 1e-6 and five or six 1e-10; ``"compiled"``: 16 per half period for
        :math:`|\sigma|^{1/2}` (STA, PFSM at rho = 1/2: locked levels), else 32).
    method : ``"shooting"`` (any controller), or ``"exact"`` for a relay (FOSMC without boundary
        layer; symmetric orbits): the closed form of :mod:`chatter_gym.orbits._relay`, Newton on
        the half period from the guess's frequency, exact to rounding, no time steps (``steps``,
        ``rtol``, ``max_steps`` and ``fd_step`` do not apply; ``error`` is Newton's last step). With
        neither ``guess`` nor ``x0`` it starts from the relay's describing-function frequencies
        (:mod:`chatter_gym.orbits._start`) and returns the stable orbit of largest amplitude
        that Newton reaches from them, without a simulation; if none is stable, the simulation from
        ``x0 = 1`` decides, as for shooting. Give ``x0`` for the orbit the loop settles on from there.
        ``"compiled"``: shooting for symmetric orbits without boundary layer, the whole Newton and its
        levels in one numba call over the kernel (:mod:`chatter_gym.orbits._compiled`), faster than
        ``"shooting"`` (``benchmarks/bench_orbit.py``). For :math:`|\sigma|^{1/2}` its levels hold the switch at one
        place in its step and are extrapolated in :math:`h^{3/2}, h^{5/2}`
        (:mod:`chatter_gym.orbits._compiled.phase_lock`): the default rtol 1e-10 is reached at 1024-2048 steps
        per half period, where shooting stops at ``max_steps`` with estimates of ~1e-9; for other controllers it
        has shooting's error estimate (levels and grid phase). Its multipliers come from a
        forward-difference Jacobian: for the locked levels the first level's (within ~2e-4 of
        shooting's: within 1e-4 on the table loops, tested; random loops in studies/orbits/README.md),
        else the finest's (~1e-5, as shooting's). Without ``guess`` and ``x0`` it starts from the
        describing-function balances and returns the stable orbit of largest amplitude that Newton
        reaches from them (:class:`NewtonFailed` if none).
    """
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    if method == "exact":
        return _exact(loop, controller, guess, symmetric, x0)
    steps = (compiled_steps(controller) if method == "compiled" else SHOOTING_STEPS) if steps is None else int(steps)
    if steps < 16 or int(max_steps) < steps:
        raise ValueError(f"steps must be >= 16 and <= max_steps, got steps={steps!r}, max_steps={max_steps!r}")
    if method == "compiled":
        return _compiled(loop, controller, guess, symmetric, x0, steps, rtol, int(max_steps))
    x0 = DEFAULT_X0 if x0 is None else x0
    flow = LoopFlow(loop, controller)
    sym = default_symmetric(flow) if symmetric is None else bool(symmetric)
    args = (loop, controller, flow, sym, steps, rtol, int(max_steps), fd_step)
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
    z, T, N, end, err, iters = converge(flow, z, T, mode, steps, sym, rtol, max_steps, fd_step)
    q = end.metrics
    spp = 2 * N if sym else N
    recording = PeriodRecording(flow, z, mode, T, spp)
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


def _exact(loop, controller, guess, symmetric, x0) -> OrbitResult:
    """``orbit(method="exact")``: the relay's closed form from the guess's frequency; without a guess,
    from the describing-function frequencies (``x0`` None) or a short simulation's period from ``x0``
    (a settled one's if that leads to an unstable orbit: as for shooting; near a fold the two orbits'
    half periods differ by less than the first's error)."""
    from ..hb.results import PeriodicSolution
    from ._relay import exact_relay_orbit, is_relay, stable_relay_orbit

    if symmetric is False:
        raise ValueError("method='exact' solves symmetric relay orbits only (symmetric must be None or True)")
    if not is_relay(controller):
        raise ValueError("method='exact' needs a relay: a FirstOrderSMC without boundary layer")

    if isinstance(guess, (PeriodicSolution, OrbitResult)):
        return exact_relay_orbit(loop, controller, float(guess.frequency))
    if guess is not None:
        try:
            T = float(guess[1])
        except (TypeError, ValueError, IndexError):
            raise ValueError("guess must be None, a PeriodicSolution, an OrbitResult or (z, T, mode)") from None
        return exact_relay_orbit(loop, controller, 2 * math.pi / T if T else math.nan)
    if x0 is None:  # the describing function's frequencies: no simulation unless none leads to a stable orbit
        o = stable_relay_orbit(loop, controller)
        if o is not None:
            return o
        x0 = DEFAULT_X0
    flow = LoopFlow(loop, controller)
    _, T, _ = guess_from_simulation(loop, controller, flow, x0=x0, steps_per_period=RELAY_GUESS_STEPS_PER_PERIOD,
                                    **LOOSE_GUESS)
    try:
        o = exact_relay_orbit(loop, controller, 2 * math.pi / T)
        if o.stable:
            return o
    except ValueError:
        pass
    _, T, _ = guess_from_simulation(loop, controller, flow, x0=x0, steps_per_period=RELAY_GUESS_STEPS_PER_PERIOD)
    return exact_relay_orbit(loop, controller, 2 * math.pi / T)


def _compiled(loop, controller, guess, symmetric, x0, steps, rtol, max_steps) -> OrbitResult:
    """``orbit(method="compiled")``: :func:`.compiled_orbit.compiled_orbit` from the guess, from the
    describing-function balances (no guess, no ``x0``), or from the simulation from ``x0``."""
    if symmetric is False:
        raise ValueError("method='compiled' solves symmetric orbits only (symmetric must be None or True); "
                         "use method='shooting'")
    if guess is None and x0 is not None:
        guess = guess_from_simulation(loop, controller, LoopFlow(loop, controller), x0=x0, **LOOSE_GUESS)
    return compiled_orbit(loop, controller, guess=guess, steps=steps, rtol=rtol, max_steps=max_steps)


def _initial(flow, guess):
    from ..hb.results import PeriodicSolution

    if isinstance(guess, PeriodicSolution):
        return guess_from_hb(flow, guess.amplitude, guess.frequency)
    return state_guess(guess, flow.d)
