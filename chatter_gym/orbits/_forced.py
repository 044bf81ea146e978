r"""The forced (disturbed) loop: stroboscopic map at the disturbance period, its largest Lyapunov
exponent and a verdict periodic / quasi-periodic / chaotic.

The stroboscopic map :math:`P: z(kT_d) \mapsto z((k+1)T_d)`, :math:`T_d = 2\pi/\Omega`, is the kernel
run over one disturbance period from phase 0 (:class:`StroboscopicMap`; the mode rides along as a
component of weight 0). Its largest Lyapunov exponent (per unit time) is

* negative for a locked periodic response (then the section is a finite set of points, and the
  lock period :math:`qT_d` is found directly as the smallest :math:`q` with :math:`z_{k+q} = z_k`);
* zero for a quasi-periodic response (the section is a closed curve);
* positive for chaos.

Beside it, the 0-1 test for chaos (:func:`zero_one_test`, below) on sigma at the section gives
``zero_one`` (K near 1: chaos, near 0: regular), an independent check of the exponent's verdict.

:func:`forced_dynamics` checks the exponent's convergence on two run lengths and two step sizes
and classifies from the least favourable of them with a :math:`3\sigma` margin (``"undecided"`` if
the checks disagree).

Largest Lyapunov exponent by Benettin's method over any flow-map callable, and the reference
chaotic system (Lorenz) it is checked on.

A flow map advances a batch of states by a fixed time :math:`\tau`: ``flow(X) -> X`` with ``X (K, d)``.
Two copies are advanced together - the reference and one at distance :math:`d_0` - and after each
map the distance is measured (weighted norm; weight 0 for discrete components such as a controller
mode, which are copied from the reference) and reset to :math:`d_0` along the current separation:

.. math:: \lambda = \frac{1}{n\tau}\sum_{k=1}^{n}\ln\frac{\|\delta_k\|}{d_0}.

The error bar is the standard error of the means of ``blocks`` consecutive blocks of the
iterations (after ``transient`` discarded ones), which is honest for a correlated series when the
blocks are long against the correlation time.

The 0-1 test for chaos (Gottwald & Melbourne, SIAM J. Appl. Dyn. Syst. 8, 2009, the
correlation method), a second, independent verdict beside the Lyapunov exponent.

For an observable :math:`\phi_j` and a frequency :math:`c`, the translation variables
:math:`p_n = \sum_{j\le n}\phi_j\cos jc`, :math:`q_n = \sum_{j\le n}\phi_j\sin jc` are bounded for a
regular (periodic or quasi-periodic) series and behave like a Brownian motion for a chaotic one. The
mean square displacement, with its oscillating part removed,

.. math:: D_c(n) = \frac{1}{N-n}\sum_{j=1}^{N-n}\left[(p_{j+n}-p_j)^2 + (q_{j+n}-q_j)^2\right]
          - \bar\phi^2\,\frac{1-\cos nc}{1-\cos c},

grows linearly in :math:`n` for chaos and stays bounded otherwise. :math:`K_c` is the correlation of
:math:`D_c(n)` with :math:`n` (:math:`n \le N/10`); :math:`K` is the median over random
:math:`c \in (\pi/5, 4\pi/5)`: near 1 for chaos, near 0 for regular dynamics.

It needs a long series: a few hundred stroboscopic points for a lock of a few periods (``n <= N/10``
must span many of them; studies/orbits/README.md).
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from numba import njit

from ..hb.results import _json
from ..params import Disturbance, Loop
from ..sim.batch import LoopBatch
from ..sim.stepsize import step_size
from ._shooting import LoopFlow


#: Largest exponent of Lorenz (sigma=10, rho=28, beta=8/3): 0.9056 (Sprott, *Chaos and Time-Series
#: Analysis*, 2003, Table A.1). A check for the estimator, never a value it returns.
LORENZ_EXPONENT = 0.9056


@dataclass(frozen=True)
class LyapunovEstimate:
    """``exponent`` (per unit time) with its ``error`` (standard error of the block means)."""

    exponent: float
    error: float
    block_exponents: tuple
    iterations: int
    tau: float

    def to_dict(self) -> dict:
        return _json({"exponent": self.exponent, "error": self.error, "iterations": self.iterations,
                      "tau": self.tau, "block_exponents": list(self.block_exponents)})


def largest_lyapunov(flow, x0, tau: float, iterations: int, *, d0: float = 1e-8, transient: int = 0,
                     blocks: int = 10, weights=None, seed: int = 0) -> LyapunovEstimate:
    """Benettin estimate of the largest exponent of ``flow`` (time ``tau`` per call) from ``x0``.

    ``d0`` is relative to the weighted norm of ``x0``; ``weights`` (default all 1) weight the
    components in the norm: give 0 to discrete components (never perturbed, copied from the reference).
    """
    x = np.array(x0, dtype=float)
    d = x.size
    w = np.ones(d) if weights is None else np.asarray(weights, dtype=float)
    if iterations < blocks or blocks < 2:
        raise ValueError(f"iterations must be >= blocks >= 2, got iterations={iterations}, blocks={blocks}")
    if not (tau > 0 and d0 > 0):
        raise ValueError("tau and d0 must be > 0")
    scale = max(float(np.linalg.norm(w * x)), 1e-300)
    dist0 = d0 * scale
    e = np.random.default_rng(seed).standard_normal(d) * (w > 0)
    y = x + dist0 * e / np.linalg.norm(w * e)
    logs = np.empty(iterations)
    for k in range(transient + iterations):
        X = flow(np.stack([x, y]))
        x, y = X[0], X[1]
        delta = w * (y - x)
        dist = float(np.linalg.norm(delta))
        if not (dist > 0 and math.isfinite(dist)):
            raise FloatingPointError("the two copies coincide or diverged: change d0 or tau")
        if k >= transient:
            logs[k - transient] = math.log(dist / dist0)
        y = np.where(w > 0, x + (y - x) * (dist0 / dist), x)
    per_block = np.array([b.mean() / tau for b in np.array_split(logs, blocks)])
    return LyapunovEstimate(float(logs.mean() / tau), float(per_block.std(ddof=1) / math.sqrt(blocks)),
                            tuple(float(v) for v in per_block), int(iterations), float(tau))


@njit(cache=True)
def _lorenz_rk4(X, tau, steps, s, r, b):
    h = tau / steps
    out = X.copy()
    for i in range(out.shape[0]):
        x, y, z = out[i, 0], out[i, 1], out[i, 2]
        for _ in range(steps):
            k1x, k1y, k1z = s * (y - x), x * (r - z) - y, x * y - b * z
            x2, y2, z2 = x + 0.5 * h * k1x, y + 0.5 * h * k1y, z + 0.5 * h * k1z
            k2x, k2y, k2z = s * (y2 - x2), x2 * (r - z2) - y2, x2 * y2 - b * z2
            x3, y3, z3 = x + 0.5 * h * k2x, y + 0.5 * h * k2y, z + 0.5 * h * k2z
            k3x, k3y, k3z = s * (y3 - x3), x3 * (r - z3) - y3, x3 * y3 - b * z3
            x4, y4, z4 = x + h * k3x, y + h * k3y, z + h * k3z
            k4x, k4y, k4z = s * (y4 - x4), x4 * (r - z4) - y4, x4 * y4 - b * z4
            x += h / 6 * (k1x + 2 * k2x + 2 * k3x + k4x)
            y += h / 6 * (k1y + 2 * k2y + 2 * k3y + k4y)
            z += h / 6 * (k1z + 2 * k2z + 2 * k3z + k4z)
        out[i, 0], out[i, 1], out[i, 2] = x, y, z
    return out


def lorenz_map(tau: float = 0.5, dt: float = 0.005, sigma: float = 10.0, rho: float = 28.0,
               beta: float = 8.0 / 3.0):
    """Flow map of the Lorenz system over ``tau`` (RK4, step ``dt``): the estimator's chaotic reference."""
    steps = max(1, int(round(tau / dt)))
    return lambda X: _lorenz_rk4(np.ascontiguousarray(X, dtype=float), tau, steps, sigma, rho, beta)


def zero_one_test(phi, n_c: int = 100, seed: int = 0) -> float:
    """Median K over ``n_c`` random frequencies (module docstring) of the series ``phi``."""
    phi = np.asarray(phi, dtype=float).ravel()
    N = phi.size
    if N < 100 or not np.all(np.isfinite(phi)):
        raise ValueError(f"phi must be at least 100 finite values, got {N}")
    if np.ptp(phi) <= 1e-9 * max(float(np.max(np.abs(phi))), 1e-300):
        return 0.0  # a constant series (a period-1 lock) is regular; D would be round-off only
    ncut = N // 10
    n = np.arange(1, ncut + 1)
    j = np.arange(1, N + 1)
    mean2 = phi.mean() ** 2
    Ks = []
    for c in np.random.default_rng(seed).uniform(np.pi / 5, 4 * np.pi / 5, n_c):
        p, q = np.cumsum(phi * np.cos(j * c)), np.cumsum(phi * np.sin(j * c))
        M = np.array([np.mean((p[k:] - p[:-k]) ** 2 + (q[k:] - q[:-k]) ** 2) for k in n])
        D = M - mean2 * (1 - np.cos(n * c)) / (1 - np.cos(c))
        Ks.append(np.corrcoef(n, D)[0, 1] if np.std(D) > 0 else 0.0)
    return float(np.median(Ks))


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
    """Smallest q with the last ``tail`` section points repeating after q to ``LOCK_RTOL``, else None.

    A short section (fewer than ``tail + max_q`` points) tries periods up to half its length, each on
    at least as many points as the period.

    >>> lock_period(np.array([[1.0, 0], [2.0, 0]] * 10))
    2
    """
    S = np.asarray(section)[:, :-1]
    n = S.shape[0]
    max_q = min(max_q, n // 2)
    if max_q < 1:
        return None
    tail = min(tail, n - max_q)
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
        from ._results import plot_section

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
