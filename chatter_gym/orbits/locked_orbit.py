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
from .extrapolation import extrapolate
from .flow import PeriodRecording
from .levels import QUANTITIES, level_quantities
from .phase_lock import locked_levels
from .results import OrbitResult
from .section import time_from_base
from .shooting import NewtonFailed, floquet

__all__ = ["LOCKED_STEPS", "EXPONENTS", "NEXT_ORDER", "LockUnsuitable", "locks_phase", "locked_solve", "locked_result"]

#: First level, in steps per half period (the extrapolation is asymptotic from 16 on: docs/orbits.md).
LOCKED_STEPS = 16
#: The exponents of the locked levels' error, in the step, and the order taken for what is left.
EXPONENTS, NEXT_ORDER = (1.5, 2.5), 3.0
#: Levels of the first call (16 ... 128 by default: the estimate after them is ~3e-7 on the table cases).
FIRST_LEVELS = 4
MAXITER = 30
# the levels' values: Newton's T, the level quantities (:func:`_values`), then the section crossing's time after
# the mirror point (not extrapolated: the base point moves with the level) and its state
_KEYS = ("T", "period", "amplitude", "power", "first_harmonic")


class LockUnsuitable(NewtonFailed):
    """The orbit is not one the lock makes a clean series of (more than two switches a period): the
    caller solves it at unlocked levels instead (:func:`.compiled_orbit.compiled_orbit`)."""


def locks_phase(controller) -> bool:
    """Whether the compiled path solves ``controller`` at locked levels: |sigma|^(1/2) without boundary
    layer, whose error series (exponents :data:`EXPONENTS`) is measured (docs/orbits.md)."""
    return isinstance(controller, (SuperTwisting, PowerFractional)) and controller.rho == 0.5


def _values(mets: np.ndarray) -> np.ndarray:
    """The level quantities (:func:`~chatter_gym.orbits.levels.level_quantities`) of each level's raw
    metrics row: period, amplitude, power, first harmonic."""
    return np.array([[q[k] for k in QUANTITIES] for q in map(level_quantities, mets)])


def locked_solve(p, controller, y, steps: int, rtol: float, max_steps: int):
    """The locked levels from the guess y (z on the arc of mode +1, T) until the extrapolation's estimate
    is below rtol for every quantity, or the next level would pass ``max_steps`` (at least two levels).
    The first numba call runs :data:`FIRST_LEVELS` levels (what rtol 1e-6 needs), each later call one.
    Returns (values (levels, k), their extrapolation and its error (:func:`errors`), the finest y, its N,
    the first level's Jacobian, iterations)."""
    tol = min(max(1e-2 * rtol, 1e-13), 1e-8)  # each level's Newton error enters the extrapolation ~3 times
    y = np.array(y, dtype=float)
    count = min(FIRST_LEVELS, max(2, int(np.log2(max_steps // steps)) + 1))
    N, J, delta = 0, np.zeros((y.size, y.size)), np.zeros(y.size)  # N: the last level solved, none yet
    rows, iters = [], 0
    while True:
        status, N, it, Ts, mets, secs, J, _ = locked_levels(p.rows, p.bound, p.n, p.has_v, p.k2, y, steps, N, J, delta,
                                                            count, tol, MAXITER)
        iters += it
        if status != OK:
            kind = LockUnsuitable if status == SWITCHES else NewtonFailed
            raise kind(f"compiled shooting at {N} steps per half period: {STATUS_MESSAGES[status]}")
        rows.extend(np.concatenate([Ts[:, None], _values(mets), secs], axis=1))
        value, err = errors(np.array(rows))
        if max(err.values()) <= rtol or 2 * N > max_steps:
            return np.array(rows), value, err, y, N, J, iters
        count = 1


def errors(values: np.ndarray):
    """The extrapolated values of the levels ``values`` and the relative error estimate of each of
    :data:`~chatter_gym.orbits.levels.QUANTITIES` (the period's: the larger of Newton's T and the
    markers' period)."""
    value, err, _ = extrapolate(values, EXPONENTS, NEXT_ORDER)
    rel = err / np.maximum(np.abs(value), 1e-300)
    out = dict(zip(_KEYS, rel[:len(_KEYS)]))
    out["period"] = max(out["period"], out.pop("T"))
    return value, {k: float(out[k]) for k in QUANTITIES}


def locked_result(loop, controller, p, rows, value, err, y, N, J, iters) -> OrbitResult:
    """The :class:`OrbitResult` of :func:`locked_solve`'s levels."""
    d = y.size - 1
    T = float(value[0])
    # the Jacobian of shooting's G = phi_{T/2}(z) + z is minus the locked residual's first d rows
    lam, half = floquet(-J[:d, :], True)
    z = y[:d].copy()
    t_sec = time_from_base(float(rows[-1][len(_KEYS)]), float(y[d]))  # the crossing, after the mirror point
    return OrbitResult(loop=loop, controller=controller, period=T, amplitude=float(value[2]),
                       power=float(value[3]), first_harmonic=float(value[4]),
                       multipliers=tuple(complex(x) for x in lam), half_period_multipliers=tuple(complex(x) for x in half),
                       symmetric=True, state=tuple(z), mode=1, section_state=tuple(float(x) for x in value[len(_KEYS) + 1:]),
                       section_time=t_sec, steps=N, error=err, newton_iterations=iters,
                       measured_period=float(value[1]),
                       recording=PeriodRecording((loop, controller), z, 1, float(y[d]), 2 * N))
