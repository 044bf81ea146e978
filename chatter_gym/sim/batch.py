r"""``LoopBatch``: N independent loops packed for the kernel, advanced in place.

This is the only entry to the physics (the private kernel :mod:`chatter_gym.sim._kernel`, imported
by no other module): :func:`~chatter_gym.simulate`,
the environment, the evaluation scripts and the CLI all go through it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import numpy as np

from ..params import Disturbance, Loop
from ._kernel import layout
from ._kernel.driver import run_batch, run_batch_serial
from .controllers import controller_row, initial_mode
from .metrics import chattering_metrics
from .realization import realize
from .stepsize import step_size

__all__ = ["LoopBatch", "DEFAULT_STATE_BOUND"]

#: A state component beyond this magnitude ends the run as diverged.
DEFAULT_STATE_BOUND = 1e12
#: Below this many loop-steps in one call, one thread beats waking the thread pool.
PARALLEL_MIN_STEPS = 200_000


class LoopBatch:
    """N loops (loop, controller, disturbance, initial sigma) with their own time and step.

    Parameters
    ----------
    loops, controllers, disturbances : sequences of length N (a single object is broadcast)
    x0 : initial sigma for each loop (actuator at rest, least-norm plant state), default 1
    state0 : optional (N, n_i) initial linear states (overrides ``x0``) in canonical coordinates
    dt : step(s); default :func:`~chatter_gym.sim.stepsize.step_size` of each loop
    bound : divergence bound on every state component
    """

    def __init__(self, loops, controllers, disturbances=None, x0=1.0, *, dt=None, state0=None,
                 bound: float = DEFAULT_STATE_BOUND):
        loops = _as_list(loops, Loop)
        N = len(loops)
        controllers = _broadcast(controllers, N, "controllers")
        if disturbances is None:
            disturbances = Disturbance()
        disturbances = _broadcast(disturbances, N, "disturbances")
        x0 = np.broadcast_to(np.asarray(x0, dtype=float), (N,)).copy()
        if not np.all(np.isfinite(x0)):
            raise ValueError("x0 must be finite")
        if not (bound > 0 and math.isfinite(bound)):
            raise ValueError(f"bound must be finite and > 0, got {bound!r}")
        self.N = N
        # the controllers live only in the kernel rows self.ctrl (set_controllers), so they cannot go stale
        self.loops, self.disturbances = loops, disturbances
        self.realizations = [realize(lp) for lp in loops]
        n = max(r.n for r in self.realizations)
        self.nx = np.array([r.n for r in self.realizations], dtype=np.int64)
        self.n = n
        self.A = np.zeros((N, n, n))
        self.Bu = np.zeros((N, n))
        self.Bf = np.zeros((N, n))
        self.C = np.zeros((N, n))
        self.Cu = np.zeros((N, n))
        self.Du = np.zeros(N)
        self.X = np.zeros((N, n + 1))
        for i, r in enumerate(self.realizations):
            k = r.n
            self.A[i, :k, :k] = r.A
            self.Bu[i, :k], self.Bf[i, :k], self.C[i, :k], self.Cu[i, :k] = r.Bu, r.Bf, r.C, r.Cu
            self.Du[i] = r.Du
            if state0 is not None:
                s = np.asarray(state0[i], dtype=float)
                if s.shape != (k,) or not np.all(np.isfinite(s)):
                    raise ValueError(f"state0[{i}] must be {k} finite numbers")
                self.X[i, :k] = np.linalg.solve(r.T, s)
            else:
                self.X[i, :k] = r.state_from_sigma(x0[i])
        self.ctrl = np.zeros((N, layout.N_CTRL))
        self.set_controllers(controllers)
        self.dist = np.array([[d.alpha, d.Omega, d.phase] for d in disturbances], dtype=float).reshape(N, 3)
        if dt is None:
            self.dt = np.array([step_size(lp, d) for lp, d in zip(loops, disturbances)])
        else:
            self.dt = np.broadcast_to(np.asarray(dt, dtype=float), (N,)).copy()
            if not np.all((self.dt > 0) & np.isfinite(self.dt)):
                raise ValueError(f"dt must be finite and > 0, got {dt!r}")
        sig0 = np.einsum("ij,ij->i", self.C, self.X[:, :n])
        self.modes = np.array([initial_mode(c, s) for c, s in zip(controllers, sig0)], dtype=np.int64)
        self.marks = np.zeros((N, 2))
        self.marks[:, layout.K_TMARK] = -1e300
        self.t = np.zeros(N)
        self.bound = float(bound)
        self.diverged = np.zeros(N, dtype=bool)

    def set_controllers(self, controllers, index=None) -> None:
        """Replace the controllers of all loops (or of ``index``) from the next advance on.

        The integrator state ``v`` is kept: a change of gains is bumpless."""
        idx = range(self.N) if index is None else np.atleast_1d(index)
        controllers = _broadcast(controllers, len(idx), "controllers")
        for j, i in enumerate(idx):
            self.ctrl[i] = controller_row(controllers[j])

    @property
    def sigma(self) -> np.ndarray:
        return np.einsum("ij,ij->i", self.C, self.X[:, :self.n])

    def advance(self, duration, measure_from=0.0, record_every: int = 0, first_harmonic: bool = True):
        """Advance every loop by ``duration`` (rounded to whole steps), measuring from
        ``measure_from`` after the current time. Returns a dict of metric arrays (see
        :func:`~chatter_gym.sim.metrics.chattering_metrics`) and, if ``record_every``, the record
        ``(N, R, 4)`` = [t, sigma, u, ubar] as ``"record"``. Diverged loops stay frozen.
        ``first_harmonic=False`` skips its projection (``first_harmonic`` and
        ``power_first_harmonic`` are then 0), which saves two trigonometric calls per RK stage."""
        duration = np.broadcast_to(np.asarray(duration, dtype=float), (self.N,))
        nsteps = np.where(self.diverged, 0, np.maximum(np.rint(duration / self.dt), 0)).astype(np.int64)
        tmeas = self.t + np.broadcast_to(np.asarray(measure_from, dtype=float), (self.N,))
        R = int(nsteps.max() // record_every + 1) if record_every > 0 else 1
        rec = np.full((self.N, R, 4), np.nan)
        met = np.zeros((self.N, layout.N_METRICS))
        run = run_batch if (self.N > 1 and int(nsteps.sum()) >= PARALLEL_MIN_STEPS) else run_batch_serial
        run(self.X, self.modes, self.marks, self.A, self.Bu, self.Bf, self.C, self.Cu,
                         self.Du, self.ctrl, self.dist, self.t.copy(), self.dt, nsteps, tmeas,
                         self.bound, rec, int(record_every), met, self.nx, bool(first_harmonic))
        div = met[:, layout.M_DIVERGED] != 0
        self.t = np.where(div, met[:, layout.M_TDIV], self.t + nsteps * self.dt)
        self.diverged |= div
        out = chattering_metrics({name: met[:, j] for j, name in enumerate(layout.METRIC_COLUMNS)})
        out["diverged"] = self.diverged.copy()
        if record_every > 0:
            out["record"] = rec
        return out


def _as_list(obj, cls) -> list:
    return [obj] if isinstance(obj, cls) else list(obj)


def _broadcast(obj, N: int, name: str) -> list:
    if isinstance(obj, Sequence) and not isinstance(obj, (str, bytes)):
        lst = list(obj)
        if len(lst) != N:
            raise ValueError(f"{name} must have length {N}, got {len(lst)}")
        return lst
    return [obj] * N
