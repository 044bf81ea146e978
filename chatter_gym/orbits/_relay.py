r"""``orbit(method="exact")``: the symmetric relay orbit in closed form (FOSMC, ideal or with hysteresis).

The closed form is :func:`chatter_gym.hb.relay_orbit.relay_core` (Newton on the half period, the
amplitude, power, first harmonic and saltation multipliers, no time stepping). Here it runs in the
coordinates of :class:`~chatter_gym.orbits.LoopFlow` (the simulator's realisation of the loop), so
that :class:`~chatter_gym.orbits.OrbitResult` is the same object the shooting returns, with the
kernel's recording of one period as its ``trajectory``. Without a start frequency, the starts are
the relay's describing-function balances (:func:`._start.balance_roots`, in numba).
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from ..hb.relay_orbit import NOT_CONVERGED, NOT_VALID, ORBIT, relay_core
from ..params import FirstOrderSMC, Loop
from ..sim.realization import realize
from ._results import OrbitResult
from ._shooting import PeriodRecording
from ._start import balance_roots

#: steps of the kernel's recording of one period (``OrbitResult.trajectory``)
RECORD_STEPS = 128
#: Newton's iterations on the half period, and the grid of the amplitude's search over it
MAXITER, N_GRID = 50, 64
#: :func:`_stable_from_balance`'s status when no balance leads to a stable orbit
NO_STABLE = 3


def is_relay(controller) -> bool:
    """Whether the closed form applies: FOSMC, ideal or with hysteresis, without boundary layer."""
    return isinstance(controller, FirstOrderSMC) and controller.boundary_layer == 0


def exact_relay_orbit(loop: Loop, controller: FirstOrderSMC, frequency: float, *, n_grid: int = N_GRID,
                      maxiter: int = MAXITER) -> OrbitResult:
    r"""The symmetric orbit of the relay loop in closed form, by Newton on the half period from
    :math:`h_0 = \pi/\omega` (``frequency``: e.g. harmonic balance's). Raises ``ValueError`` for a
    boundary layer (not a relay) and when Newton fails or lands on no valid orbit (a switch before
    :math:`h`, or :math:`\sigma` not rising at the section)."""
    if not is_relay(controller):
        raise ValueError("controller must be a FirstOrderSMC without boundary layer (a relay)")
    if not (isinstance(frequency, (int, float)) and math.isfinite(frequency) and frequency > 0):
        raise ValueError(f"frequency must be a finite number > 0, got {frequency!r}")
    out = _RelayProblem(loop, controller).orbit(frequency, int(n_grid), int(maxiter))
    if isinstance(out, str):
        raise ValueError(f"{out} from frequency {frequency!r}")
    return out


@njit(cache=True, error_model="numpy")
def _stable_from_balance(num, den, A, Bu, C, M, b, maxiter, n_grid):
    """:func:`stable_relay_orbit` in one call: the balance frequencies, the orbit from each, and the
    stable one of largest amplitude (status :data:`NO_STABLE` when there is none)."""
    best = (NO_STABLE, math.nan, 0, math.nan, np.zeros(A.shape[0]), -1.0, math.nan, math.nan,
            np.zeros(A.shape[0] - 1, dtype=np.complex128))
    for w in balance_roots(num, den, math.pi * b / (4.0 * M)):
        out = relay_core(A, Bu, C, M, b, math.pi / w, maxiter, n_grid)
        if out[0] == ORBIT and out[5] > best[5] and (out[8].size == 0 or np.max(np.abs(out[8])) < 1.0):
            best = out
    return best


def stable_relay_orbit(loop: Loop, controller: FirstOrderSMC) -> OrbitResult | None:
    """The stable symmetric orbit of largest amplitude among those Newton reaches from the relay's
    describing-function frequencies (:func:`._start.balance_frequencies`), or None."""
    problem = _RelayProblem(loop, controller)
    W = loop.W
    out = _stable_from_balance(np.asarray(W.num, dtype=float), np.asarray(W.den, dtype=float), problem.A,
                               problem.Bu, problem.C, problem.M, problem.b, MAXITER, N_GRID)
    return None if out[0] == NO_STABLE else problem.result(out)


class _RelayProblem:
    """One relay loop realised once (the realisation costs more than an orbit), its orbits from
    start frequencies."""

    def __init__(self, loop: Loop, controller: FirstOrderSMC):
        self.loop, self.controller = loop, controller
        r = realize(loop)
        self.A, self.Bu, self.C = (np.ascontiguousarray(v, dtype=float) for v in (r.A, r.Bu, r.C))
        self.M, self.b = float(controller.M), float(controller.hysteresis)

    def orbit(self, frequency: float, n_grid: int = N_GRID, maxiter: int = MAXITER):
        """The orbit Newton reaches from ``frequency``, or why there is none (a string)."""
        out = relay_core(self.A, self.Bu, self.C, self.M, self.b, math.pi / frequency, maxiter, n_grid)
        if out[0] == NOT_CONVERGED:
            return "no relay orbit found (Newton did not converge)"
        if out[0] == NOT_VALID:
            return "Newton found no valid symmetric relay orbit"
        return self.result(out)

    def result(self, core) -> OrbitResult:
        """The OrbitResult of a valid orbit from :func:`~chatter_gym.hb.relay_orbit.relay_core`'s output."""
        _, h, iters, rel, z0, amp, power, first, half = core
        half = half[np.argsort(-np.abs(half))]
        T = 2 * h
        err = dict.fromkeys(("period", "amplitude", "power", "first_harmonic"), float(rel))
        state = tuple(z0.tolist())
        return OrbitResult(loop=self.loop, controller=self.controller, period=T, amplitude=amp, power=power,
                           first_harmonic=first, multipliers=tuple((half * half).tolist()),
                           half_period_multipliers=tuple(half.tolist()), symmetric=True, state=state, mode=1,
                           section_state=state, section_time=0.0, steps=0, error=err, newton_iterations=iters,
                           measured_period=T,
                           # the trajectory (plots) is the kernel's, recorded when first read, as for a shot orbit
                           recording=PeriodRecording((self.loop, self.controller), z0, 1, T, RECORD_STEPS))
