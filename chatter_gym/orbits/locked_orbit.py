r"""``orbit(method="compiled")`` for :math:`|\sigma|^{1/2}` (super-twisting and PFSM at rho = 1/2):
phase-locked levels (:mod:`.phase_lock`) and Richardson's extrapolation of them (:mod:`.extrapolation`).

Level N (steps per half period) is the discrete orbit whose up marker lies a quarter of the way into
its step at every level, about a quarter period after the mirror point of its base point (``lock``
steps, :mod:`.phase_lock`). Its error is then :math:`a h^{3/2} + b h^{5/2} + O(h^3)` (docs/orbits.md, "Phase-locked levels"),
and the levels N0, 2 N0, ... are extrapolated with the exponents 3/2 and 5/2 until the estimate of
every quantity is below ``rtol``: the difference of the last two extrapolants over :math:`2^3 - 1`, a
bound for a remainder of order 3 or more (measured: ~4). The period, amplitude, power, first harmonic,
measured period and the section state are extrapolated; the base point ``state`` is the finest level's
(it moves with the level by up to a quarter of the first level's step), and the multipliers come from
the forward-difference Jacobian of the first level's orbit, where the lock keeps the map smooth.
"""

from __future__ import annotations

import numpy as np

from ..params import PowerFractional, SuperTwisting
from .compiled import OK, STATUS_MESSAGES, SWITCHES
from .flow import PeriodRecording
from .quantities import QUANTITIES
from .phase_lock import EXPONENTS, NEXT_ORDER, locked_levels
from .results import OrbitResult
from .section import time_from_base
from .shooting import NewtonFailed

__all__ = ["LOCKED_STEPS", "EXPONENTS", "NEXT_ORDER", "LockUnsuitable", "locks_phase", "newton_tol", "locked_solve",
           "locked_result"]

#: First level, in steps per half period (the extrapolation is asymptotic from 16 on: docs/orbits.md).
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
    caller solves it at unlocked levels instead (:func:`.compiled_orbit.compiled_orbit`)."""


def locks_phase(controller) -> bool:
    """Whether the compiled path solves ``controller`` at locked levels: |sigma|^(1/2) without boundary
    layer, whose error series (exponents :data:`EXPONENTS`) is measured (docs/orbits.md)."""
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
                                                                     FIRST_LEVELS, rtol, max_steps, tol, MAXITER)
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
