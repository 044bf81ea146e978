r"""The forced (disturbed) loop: stroboscopic map at the disturbance period, its largest Lyapunov
exponent and a verdict periodic / quasi-periodic / chaotic.

The stroboscopic map :math:`P: z(kT_d) \mapsto z((k+1)T_d)`, :math:`T_d = 2\pi/\Omega`, is the kernel
run over one disturbance period from phase 0 (:class:`StroboscopicMap`; the mode rides along as a
component of weight 0). Its largest Lyapunov exponent (per unit time) is

* negative for a locked periodic response (then the section is a finite set of points, and the
  lock period :math:`qT_d` is found directly as the smallest :math:`q` with :math:`z_{k+q} = z_k`);
* zero for a quasi-periodic response (the section is a closed curve);
* positive for chaos.

Beside it, the 0-1 test for chaos (:mod:`chatter_gym.orbits.chaos01`) on sigma at the section gives
``zero_one`` (K near 1: chaos, near 0: regular), an independent check of the exponent's verdict.

:func:`forced_dynamics` checks the exponent's convergence on two run lengths and two step sizes
and classifies from the least favourable of them with a :math:`3\sigma` margin (``"undecided"`` if
the checks disagree).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..sim.batch import LoopBatch
from ..hb.results import _json
from ..params import Disturbance, Loop
from ..sim.stepsize import step_size
from .chaos01 import zero_one_test
from .flow import LoopFlow
from .lyapunov import LyapunovEstimate, largest_lyapunov

__all__ = ["StroboscopicMap", "ForcedDynamics", "forced_dynamics", "lock_period", "LOCK_RTOL"]

#: A section returns to itself (a lock) when it repeats to this relative distance.
LOCK_RTOL = 1e-7


class StroboscopicMap:
    """Flow map over ``periods`` disturbance periods on rows ``[z, mode]``, ``steps`` kernel steps per
    disturbance period; ``section`` collects the reference row's states (row 0 of every call)."""

    def __init__(self, loop: Loop, controller, disturbance: Disturbance, steps: int, periods: int = 1):
        if disturbance.alpha <= 0:
            raise ValueError("the stroboscopic map needs a disturbance with alpha > 0")
        self.flow = LoopFlow(loop, controller, disturbance)
        self.tau = periods * 2 * math.pi / disturbance.Omega
        self.steps = int(steps) * int(periods)
        self.section: list[np.ndarray] = []

    def __call__(self, X):
        X = np.atleast_2d(X)
        d = self.flow.d
        out = self.flow.advance(X[:, :d], np.rint(X[:, d]).astype(np.int64), self.tau, self.steps)
        if out.diverged.any():
            raise FloatingPointError("the forced loop diverged")
        Y = np.column_stack([out.z, out.modes.astype(float)])
        self.section.append(Y[0].copy())
        return Y


def settled_state(loop: Loop, controller, disturbance: Disturbance, steps: int, transient_periods: int,
                  x0: float = 1.0):
    """Row ``[z, mode]`` at a whole number of disturbance periods after a transient from ``x0``."""
    Td = 2 * math.pi / disturbance.Omega
    b = LoopBatch(loop, controller, disturbance, x0=x0, dt=Td / steps)
    b.advance(transient_periods * Td, measure_from=np.inf, metrics=False)
    flow = LoopFlow(loop, controller, disturbance)
    z = np.zeros(flow.d)
    z[:flow.n] = flow._from_canonical @ (b.realizations[0].T @ b.X[0, :b.n])
    if flow.has_v:
        z[flow.n] = b.X[0, b.n]
    return np.append(z, float(b.modes[0]))


def lock_period(section: np.ndarray, max_q: int = 64, tail: int = 128) -> int | None:
    """Smallest q with the last ``tail`` section points repeating after q to ``LOCK_RTOL``, else None."""
    S = np.asarray(section)[:, :-1]
    if S.shape[0] < tail + max_q:
        tail = max(S.shape[0] - max_q, 8)
    S = S[-(tail + max_q):]
    scale = max(float(np.max(np.abs(S))), 1e-300)
    for q in range(1, max_q + 1):
        if np.max(np.abs(S[q:] - S[:-q])) <= LOCK_RTOL * scale:
            return q
    return None


@dataclass(frozen=True)
class ForcedDynamics:
    """Verdict on the forced loop with the exponents behind it (per unit time, with standard errors).

    ``runs``: ``(label, LyapunovEstimate)`` for the base run, the run twice as long and the run with
    half the step; ``section``: the stroboscopic points ``[z, mode]`` of the base run."""

    verdict: str
    exponent: float
    error: float
    lock_period: int | None
    runs: tuple
    section: np.ndarray
    disturbance_period: float
    sigma_index: np.ndarray
    zero_one: float = float("nan")

    def to_dict(self) -> dict:
        return _json({"verdict": self.verdict, "exponent": self.exponent, "error": self.error,
                      "lock_period": self.lock_period, "zero_one_K": self.zero_one, "disturbance_period": self.disturbance_period,
                      "runs": {k: v.to_dict() for k, v in self.runs}})

    def plot(self, ax=None):
        """Stroboscopic section: sigma against the next state component at t = k T_d."""
        from .plot import plot_section

        return plot_section(self, ax)


def _classify(ests: list[LyapunovEstimate], lock: int | None) -> str:
    lo = min(e.exponent - 3 * e.error for e in ests)
    hi = max(e.exponent + 3 * e.error for e in ests)
    if hi < 0:
        return f"periodic (locked, period {lock} T_d)" if lock else "periodic (locked; period not resolved yet)"
    if lo > 0:
        return "chaotic"
    if lock is None and lo <= 0 <= hi:
        return "quasi-periodic"
    return "undecided"


def forced_dynamics(loop: Loop, controller, disturbance: Disturbance, *, iterations: int = 400,
                    periods_per_map: int = 1, transient_periods: int = 1000, steps: int | None = None,
                    blocks: int = 10, x0: float = 1.0) -> ForcedDynamics:
    """Largest Lyapunov exponent of the stroboscopic map (base run, twice as long, half the step) and
    the verdict (module docstring). ``steps`` per disturbance period defaults to the kernel's own
    step size rounded so that the period is a whole number of steps."""
    Td = 2 * math.pi / disturbance.Omega
    N = int(steps) if steps else int(math.ceil(Td / step_size(loop, disturbance)))
    runs = []
    base_section = None
    for label, n, k in (("base", iterations, 1), ("twice as long", 2 * iterations, 1), ("half step", iterations, 2)):
        x = settled_state(loop, controller, disturbance, N * k, transient_periods, x0)
        smap = StroboscopicMap(loop, controller, disturbance, N * k, periods_per_map)
        w = np.append(np.ones(smap.flow.d), 0.0)
        est = largest_lyapunov(smap, x, smap.tau, n, weights=w, blocks=blocks, transient=10)
        runs.append((label, est))
        if base_section is None:
            base_section = np.array(smap.section)
    lock = lock_period(base_section) if periods_per_map == 1 else None
    ests = [e for _, e in runs]
    base = ests[0]
    verdict = _classify(ests, lock)
    sig_index = np.asarray(LoopFlow(loop, controller).C)
    K = zero_one_test(base_section[:, :sig_index.size] @ sig_index) if len(base_section) >= 100 else float("nan")
    return ForcedDynamics(verdict, base.exponent, base.error, lock, tuple(runs), base_section, Td, sig_index, K)
