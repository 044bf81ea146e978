r"""``orbit(method="compiled")``: the symmetric orbit by shooting in numba (:mod:`.shooting`), with its
levels, metrics, multipliers and section state, from the describing-function balance.

For :math:`|\sigma|^{1/2}` (super-twisting and PFSM at rho = 1/2) the levels are phase-locked and
extrapolated (:mod:`.orbit`, first level :data:`~.orbit.LOCKED_STEPS`). For the other
controllers (the relay, other rho): Newton runs at N steps per half period (``steps``, default
:data:`COMPILED_STEPS`), then 2N, ..., each level measured by the kernel over whole periods, until
every quantity of :data:`~chatter_gym.orbits._levels.QUANTITIES` moves by less than ``divisor * rtol``
between the last two levels, as for shooting (:func:`~chatter_gym.orbits._levels.error_divisor`: 3
for STA and PFSM, whose levels converge at order ~2.5, not RK4's 4; 15 for the relay), and, for STA
and PFSM, by less than ``rtol`` when the last level is solved again with the step grid shifted by
half a step (:func:`.shooting.phase_probe`, as :func:`~chatter_gym.orbits._levels.phase_spread`).

Without a guess, the starts are the describing-function balances (for super-twisting with
:math:`\rho = 1/2` from :func:`chatter_gym.orbits._start.sta_balance` in numba; else ``harmonic_balance``'s
solutions), and the result is the stable orbit of largest amplitude among those Newton reaches.

``orbit(method="compiled")`` for :math:`|\sigma|^{1/2}` (super-twisting and PFSM at rho = 1/2):
phase-locked levels (:mod:`.phase_lock`) and Richardson's extrapolation of them (:mod:`.extrapolation`).

Level N (steps per half period) is the discrete orbit whose up marker lies a quarter of the way into
its step at every level, about a quarter period after the mirror point of its base point (``lock``
steps, :mod:`.phase_lock`). Its error is then :math:`a h^{3/2} + b h^{5/2} + O(h^3)` (docs/orbits.md),
and the levels N0, 2 N0, ... are extrapolated with the exponents 3/2 and 5/2 until the estimate of
every quantity is below ``rtol``: the difference of the last two extrapolants over :math:`2^3 - 1`, a
bound for a remainder of order 3 or more (studies/orbits/README.md). The period, amplitude, power, first harmonic,
measured period and the section state are extrapolated; the base point ``state`` is the finest level's
(it moves with the level by up to a quarter of the first level's step), and the multipliers come from
the forward-difference Jacobian of the first level's orbit, where the lock keeps the map smooth.
"""

from __future__ import annotations

import numpy as np

from ...hb import PeriodicSolution, harmonic_balance, power_constant
from ...params import Loop, PowerFractional, SuperTwisting
from ...sim.batch import DEFAULT_STATE_BOUND
from ...sim.controllers import controller_row
from ...sim.realization import realize
from .._levels import converged, depends_on_grid_phase, error_divisor, relative_change, step_doubling_error
from .._results import OrbitResult
from .._shooting import NewtonFailed, PeriodRecording, state_guess
from .._start import quasi_linear_state, sta_balance
from .floquet import floquet
from .phase_lock import locked_levels
from .quantities import QUANTITIES, level_quantities
from .section import marker_level, section_crossing, time_from_base
from .shooting import (OK, STATUS_MESSAGES, SWITCHES, core_levels, fd_jacobian, kernel_paths, phase_probe, resolved,
                       section_runs)


#: First level: steps per half period (the Newton before it runs at half of them).
COMPILED_STEPS = 32
#: c(1/2) of the super-twisting describing function (002 eq. 10), for :func:`chatter_gym.orbits._start.sta_balance`
C_HALF = power_constant(0.5)
#: The first Newton (at half the first level's steps) stops at this relative step: the level after it
#: moves the orbit by its discretisation error (~1e-5) anyway.
PRE_TOL = 1e-4
MAXITER = 30


def compiled_steps(controller) -> int:
    """The default first level of :func:`compiled_orbit` for ``controller``."""
    return LOCKED_STEPS if locks_phase(controller) else COMPILED_STEPS


class _Packed:
    """The loop's kernel rows (as LoopBatch writes them for one loop) and its balanced matrices."""

    def __init__(self, loop: Loop, controller):
        r = realize(loop)
        self.n, self.r = r.n, r
        self.rows = (r.A, r.Bu, r.Bf, r.C, r.Cu, float(r.Du), controller_row(controller), np.zeros(3))
        self.bound = r.state_bounds(DEFAULT_STATE_BOUND)
        self.has_v = isinstance(controller, SuperTwisting) and controller.k2 > 0
        self.k2 = controller.k2 if self.has_v else 0.0
        self.generic = kernel_paths(self.n)  # the kernel paths the numba calls compile


def _starts(loop: Loop, controller, p: _Packed):
    """(amplitude, frequency) of each describing-function balance."""
    if isinstance(controller, SuperTwisting) and controller.rho == 0.5 and controller.k2 > 0:
        W = loop.W
        w, a = sta_balance(np.asarray(W.num, dtype=float), np.asarray(W.den, dtype=float), controller.k1,
                           controller.k2, C_HALF)
        return list(zip(a, w))
    return [(s.amplitude, s.frequency) for s in harmonic_balance(loop, controller).solutions]


def _solve(p: _Packed, controller, y, mode, steps, rtol, max_steps):
    """Levels from (y, mode) until converged: (y, mode, N, quantities, error, chord J, mirror-point marker,
    iterations), the arguments of :func:`_result` after its first three."""
    tol = min(max(1e-3 * rtol, 1e-13), 1e-9)
    d = y.size - 1
    divisor = error_divisor(controller)
    status, done, iters, mets, marks, J, _ = core_levels(p.rows, p.bound, p.n, p.has_v, p.k2, y, mode, steps, 2,
                                                     np.zeros((d, d + 1)), tol, PRE_TOL, MAXITER, True, p.generic)
    N = steps << 1
    history = [level_quantities(m) for m in mets] if status == OK else []
    while status == OK:
        q = history[-1]
        err = step_doubling_error(history, divisor)
        last = 2 * N > max_steps
        if (converged(err, history, rtol) or last) and depends_on_grid_phase(controller):
            # as levels.converge: the grid-phase part of the error, where the step doubling is done
            status, met, _ = phase_probe(p.rows, p.bound, p.n, p.has_v, p.k2, y, mode, N, J, tol, MAXITER,
                                         p.generic)
            if status != OK:
                break
            spread = relative_change(level_quantities(met), q)
            err = {k: max(err[k], spread[k]) for k in QUANTITIES}
        if converged(err, history, rtol) or last:
            return y, mode, N, q, err, J, float(marks[-1]), iters
        N *= 2
        status, done, it, mets, marks, J, _ = core_levels(p.rows, p.bound, p.n, p.has_v, p.k2, y, mode, N, 1, J, tol,
                                                      PRE_TOL, MAXITER, False, p.generic)
        if status == OK:
            history.append(level_quantities(mets[-1]))
        iters += it
    raise NewtonFailed(f"compiled shooting at {N} steps per half period: {STATUS_MESSAGES[status]}")


def _result(loop, controller, p: _Packed, y, mode, N, q, err, J, tau, iters) -> OrbitResult:
    d = y.size - 1
    z, T = y[:d].copy(), float(y[d])
    t_sec = time_from_base(tau, T)  # tau: the first up marker after the mirror point (-z, -mode)
    times, states, _ = section_runs(p.rows, p.bound, p.n, y, mode, N, tau, p.generic)
    sec, _ = section_crossing(states[:, :p.n] @ p.r.C - marker_level(controller), times, states)
    # the multipliers: a fresh forward-difference Jacobian at the orbit of the finest level (the
    # Newton's own, from the first Newton's orbit and updated, is no Jacobian at the orbit)
    J, _ = fd_jacobian(p.rows, p.bound, p.n, p.has_v, p.k2, y, mode, N, p.generic)
    lam, half = floquet(J, True)
    return OrbitResult(loop=loop, controller=controller, period=T, amplitude=q["amplitude"], power=q["power"],
                       first_harmonic=q["first_harmonic"], multipliers=tuple(complex(x) for x in lam),
                       half_period_multipliers=tuple(complex(x) for x in half), symmetric=True,
                       state=tuple(z), mode=int(mode), section_state=tuple(sec), section_time=t_sec, steps=N,
                       error=err, newton_iterations=iters, measured_period=q["period"],
                       recording=PeriodRecording((loop, controller), z, mode, T, 2 * N))


def compiled_orbit(loop: Loop, controller, *, guess=None, steps: int | None = None, rtol: float = 1e-10,
                   max_steps: int = 1 << 15) -> OrbitResult:
    """The symmetric orbit by :mod:`.shooting` shooting (see the module docstring). ``guess``: a
    :class:`~chatter_gym.hb.PeriodicSolution`, an :class:`OrbitResult` or ``(z, T, mode)`` (z in the
    loop's balanced coordinates, as ``OrbitResult.state``); None: the balances' stable orbit of
    largest amplitude (:class:`NewtonFailed` if Newton reaches none, or none is stable)."""
    if getattr(controller, "boundary_layer", 0.0) > 0:  # so every start is in mode 1 (sigma > 0)
        raise ValueError("method='compiled' does not take a boundary layer (its kernel row depends on the step); "
                         "use method='shooting'")
    p = _Packed(loop, controller)
    steps = compiled_steps(controller) if steps is None else int(steps)
    if guess is not None:
        y, mode = _from_guess(p, guess)
        return _solve_and_build(loop, controller, p, y, mode, steps, rtol, max_steps)
    best, reasons = None, []
    for a, w in _starts(loop, controller, p):
        y = quasi_linear_state(p.r.A, p.r.Bu, p.r.C, a, w, p.has_v)
        mode = 1  # sigma at its maximum: the mode of a switch without boundary layer
        try:
            o = _solve_and_build(loop, controller, p, y, mode, steps, rtol, max_steps)
        except NewtonFailed as e:
            reasons.append(str(e))
            continue
        if o.stable and (best is None or o.amplitude > best.amplitude):
            best = o
    if best is None:
        raise NewtonFailed("no stable orbit from the describing-function balances"
                           + (f" ({'; '.join(reasons)})" if reasons else ": there are none"))
    return best


def resolved_steps(p: _Packed, T: float, steps: int, max_steps: int) -> int:
    """:func:`.shooting.resolved` for the packed loop ``p``."""
    return int(resolved(p.r.A, float(T), int(steps), int(max_steps)))


def _solve_and_build(loop, controller, p: _Packed, y, mode, steps, rtol, max_steps) -> OrbitResult:
    if locks_phase(controller):  # phase-locked levels, extrapolated (locked_orbit)
        if mode != 1:  # the mirror point is on the orbit too, in mode +1
            y, mode = np.append(-y[:-1], y[-1]), 1
        try:
            return locked_result(loop, controller, p, *locked_solve(p, controller, y, steps, rtol, max_steps))
        except LockUnsuitable:  # more switches than the lock holds: the unlocked levels (and their probe)
            steps = max(steps, COMPILED_STEPS)
    # the unlocked levels run their first Newton at half the steps
    steps = 2 * resolved_steps(p, float(y[-1]), max(steps // 2, 1), max_steps // 2)
    return _result(loop, controller, p, *_solve(p, controller, y, mode, steps, rtol, max_steps))


def _from_guess(p: _Packed, guess):
    if isinstance(guess, PeriodicSolution):
        return quasi_linear_state(p.r.A, p.r.Bu, p.r.C, guess.amplitude, guess.frequency, p.has_v), 1
    z, T, mode = state_guess(guess, p.n + int(p.has_v))
    return np.append(z, T), int(mode)


#: First level, in steps per half period (the extrapolation is asymptotic from 16 on: studies/orbits/README.md).
LOCKED_STEPS = 16
#: Levels before the first estimate (16 ... 128 by default: the estimate after them is ~3e-7 on the table cases).
FIRST_LEVELS = 4
MAXITER = 30
#: the levels' values (:func:`.phase_lock.locked_levels`' rows): Newton's T, the level quantities, then the
#: section crossing's time after the mirror point (not extrapolated: the base point moves with the level)
#: and its state
_SECTION = 1 + len(QUANTITIES)


class LockUnsuitable(NewtonFailed):
    """The orbit is not one the lock makes a clean series of (more than two switches a period): the
    caller solves it at unlocked levels instead (:func:`.orbit.compiled_orbit`)."""


def locks_phase(controller) -> bool:
    """Whether the compiled path solves ``controller`` at locked levels: |sigma|^(1/2) without boundary
    layer, whose error series (exponents :data:`EXPONENTS`) is known (studies/orbits/README.md)."""
    return isinstance(controller, (SuperTwisting, PowerFractional)) and controller.rho == 0.5


def newton_tol(rtol: float) -> float:
    """Each level's Newton tolerance (relative) for ``rtol``: each level's Newton error enters the
    extrapolation ~3 times (:func:`.phase_lock.newton_term`)."""
    return min(max(1e-2 * rtol, 1e-13), 1e-8)


def locked_solve(p, controller, y, steps: int, rtol: float, max_steps: int):
    """The locked levels from the guess y (z on the arc of mode +1, T) until the extrapolation's estimate
    is below rtol for every quantity, or the next level would pass ``max_steps`` (at least two levels,
    and :data:`FIRST_LEVELS` where max_steps allows): one numba call. Returns (the levels' rows, their
    extrapolation, its error by quantity, the finest y, its N, the multipliers and half-period multipliers
    (from the first level's Jacobian), iterations)."""
    tol = newton_tol(rtol)
    y = np.array(y, dtype=float)
    status, N, iters, rows, value, err, lam, half, _ = locked_levels(p.rows, p.bound, p.n, p.has_v, p.k2, y, steps,
                                                                     FIRST_LEVELS, rtol, max_steps, tol, MAXITER,
                                                                     p.generic)
    if status != OK:
        kind = LockUnsuitable if status == SWITCHES else NewtonFailed
        raise kind(f"compiled shooting at {N} steps per half period: {STATUS_MESSAGES[status]}")
    return rows, value, dict(zip(QUANTITIES, err.tolist())), y, N, (lam, half), iters


def locked_result(loop, controller, p, rows, value, err, y, N, multipliers, iters) -> OrbitResult:
    """The :class:`OrbitResult` of :func:`locked_solve`'s levels."""
    d = y.size - 1
    T = float(value[0])
    lam, half = multipliers
    z = y[:d].copy()
    t_sec = time_from_base(float(rows[-1][_SECTION]), float(y[d]))  # the crossing, after the mirror point
    return OrbitResult(loop=loop, controller=controller, period=T, amplitude=float(value[2]),
                       power=float(value[3]), first_harmonic=float(value[4]),
                       multipliers=tuple(lam.tolist()), half_period_multipliers=tuple(half.tolist()),
                       symmetric=True, state=tuple(z), mode=1, section_state=tuple(value[_SECTION + 1:].tolist()),
                       section_time=t_sec, steps=N, error=err, newton_iterations=iters,
                       measured_period=float(value[1]),
                       recording=PeriodRecording((loop, controller), z, 1, float(y[d]), 2 * N))
