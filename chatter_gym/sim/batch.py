r"""``LoopBatch``: N independent loops packed for the kernel, advanced in place.

This is the only writer of the kernel's arrays: :func:`~chatter_gym.simulate`, the environment,
the evaluation and the CLI all go through it. The private kernel :mod:`chatter_gym.sim._kernel`
is imported by this module and by the compiled orbit shooting of :mod:`chatter_gym.orbits`, which
calls its per-loop driver directly.
"""

from __future__ import annotations

import math
import numpy as np

from ..numba_cache import announce_compiles
from ..params import Disturbance, FirstOrderSMC, Loop, SuperTwisting
from ..validation import real_array
from ._kernel import layout
from ._kernel.driver import kernels
from .controllers import C_EPS, C_K1, C_K2, C_M, controller_row, initial_mode
from .batch_args import _as_list, _broadcast, _finite_array, _per_loop, _positive_array
from .metrics import chattering_metrics
from .realization import observability, realize
from .stepsize import phase_crossover, step_size
from .threads import run_kernel

announce_compiles()  # one line on stderr when this process compiles the kernel (a first run)

__all__ = ["LoopBatch", "DEFAULT_STATE_BOUND"]

#: A state component beyond this magnitude (canonical coordinates, as ``state0``) ends the run as diverged.
DEFAULT_STATE_BOUND = 1e12
#: A boundary layer crossed in less than this fraction of a step is integrated as the ideal relay.
THIN_LAYER_FRACTION = 1e-3
#: Most steps one advance may take (far below int64; the simulate budget is much smaller).
MAX_STEPS_PER_ADVANCE = 1e12
#: Below this many loop-steps in one call, one thread beats the thread pool (its launch costs a
#: few microseconds, ~100 plain steps, when its threads are awake; tens when they sleep).
PARALLEL_MIN_STEPS = 4_000
#: the loosest ``event_rtol`` :meth:`LoopBatch.advance` accepts: an event located to 1e-3 of its
#: sub-step moves sigma's zero by ~1e-3 h sigma', already above RK4's error at 32 steps per period
MAX_EVENT_RTOL = 1e-3
#: Rows of the two families :meth:`LoopBatch.controller_rows` writes (STA with rho = 1/2, ideal relay).
_STA_ROW = controller_row(SuperTwisting(1.0, 1.0))
_FOSMC_ROW = controller_row(FirstOrderSMC(1.0))
#: Per-loop arrays, copied row by row by :meth:`LoopBatch.assign` (lists, then padded arrays).
_PER_LOOP_LISTS = ("loops", "disturbances", "realizations")
_PER_LOOP_ARRAYS = ("nx", "Du", "ctrl", "dist", "dt", "modes", "marks", "t", "diverged")


def _realize_each(loops) -> list:
    """The realisation of each loop, one :func:`~chatter_gym.sim.realization.realize` per distinct loop
    (loops are frozen, so equal loops share it: batches of copies are common)."""
    unique = {lp: None for lp in loops}
    unique = {lp: realize(lp) for lp in unique}
    return [unique[lp] for lp in loops]


class LoopBatch:
    r"""N loops (loop, controller, disturbance, initial sigma) with their own time and step.

    Parameters
    ----------
    loops, controllers, disturbances : sequences of length N (a single object is broadcast)
    x0 : initial sigma for each loop (actuator at rest, least-norm plant state), default 1
    state0 : optional (N, n_i) initial linear states (overrides ``x0``) in canonical coordinates
    v0 : initial STA integrator state ``v`` of each loop (default 0; the kernel's ``u`` includes
        ``v`` for every controller, so a relay needs ``v = 0``)
    dt : step(s); default :func:`~chatter_gym.sim.stepsize.step_size` of each loop
    bound : divergence bound on every state component in canonical coordinates and on ``v``
        (``state_bounds``: for the balanced state, :meth:`~chatter_gym.sim.realization.Realization.state_bounds`)

    Examples
    --------
    Two FOSMC loops (:math:`M = 1.1`) advanced together for 3 s, measured over the last 2 s; the exact
    relay orbit of the first has :math:`\omega = 97.80` (:func:`~chatter_gym.hb.harmonic_balance`,
    ``method="exact"``) and the second, with an actuator twice as slow, half of it (48.90):

    >>> import numpy as np
    >>> from chatter_gym import FirstOrderSMC, Loop
    >>> batch = LoopBatch([Loop.second_order_actuator(mu=0.01), Loop.second_order_actuator(mu=0.02)],
    ...                   FirstOrderSMC(M=1.1))
    >>> m = batch.advance(3.0, measure_from=1.0)
    >>> print(np.round(m["frequency"]), np.round(batch.t, 3))
    [98. 49.] [3. 3.]
    """

    def __init__(self, loops, controllers, disturbances=None, x0=1.0, *, dt=None, state0=None, v0=0.0,
                 bound: float = DEFAULT_STATE_BOUND):
        loops = _as_list(loops, Loop, "loops")
        N = len(loops)
        controllers = _broadcast(controllers, N, "controllers")
        if disturbances is None:
            disturbances = Disturbance()
        disturbances = _broadcast(disturbances, N, "disturbances")
        for d in disturbances:
            if not isinstance(d, Disturbance):
                raise ValueError(f"disturbances must be chatter_gym.Disturbance objects, got {type(d).__name__} {d!r}")
        x0 = _finite_array(real_array("x0", x0), N, "x0")
        v0 = _finite_array(v0, N, "v0")
        if not (bound > 0 and math.isfinite(bound)):
            raise ValueError(f"bound must be finite and > 0, got {bound!r}")
        self.N = N
        # the controllers live only in the kernel rows self.ctrl (set_controllers), so they cannot go stale
        self.loops, self.disturbances = loops, disturbances
        self.realizations = _realize_each(loops)
        self.nx = np.array([r.n for r in self.realizations], dtype=np.int64)
        self.n = n = int(self.nx.max())
        self.A, self.Bu, self.Bf = np.zeros((N, n, n)), np.zeros((N, n)), np.zeros((N, n))
        self.C, self.Cu, self.Du = np.zeros((N, n)), np.zeros((N, n)), np.zeros(N)
        self.X = np.zeros((N, n + 1))
        self.bound, self.state_bounds = float(bound), np.zeros((N, n + 1))
        bounds, starts = {}, {}  # per distinct realisation (and x0): equal rows get equal bits, once
        for i, r in enumerate(self.realizations):
            if id(r) not in bounds:
                bounds[id(r)] = r.state_bounds(self.bound)
            self._write_realization(i, r, bounds[id(r)])
            if state0 is not None:
                s = real_array(f"state0[{i}]", state0[i])  # text is refused by name, not by numpy's message
                if s.shape != (r.n,) or not np.all(np.isfinite(s)):
                    raise ValueError(f"state0[{i}] must be {r.n} finite numbers (the loop's canonical state), "
                                     f"got {state0[i]!r}")
                self.X[i, :r.n] = np.linalg.solve(r.T, s)
            else:
                key = (id(r), float(x0[i]))
                if key not in starts:
                    starts[key] = r.state_from_sigma(x0[i])
                self.X[i, :r.n] = starts[key]
        self.X[:, n] = v0
        self.ctrl = np.zeros((N, layout.N_CTRL))
        self.set_controllers(controllers)
        self.dist = np.array([[d.alpha, d.Omega, d.phase] for d in disturbances], dtype=float).reshape(N, 3)
        if dt is None:  # one harmonic balance per distinct (loop, disturbance): both are frozen
            steps = {key: None for key in zip(loops, disturbances)}
            steps = {key: step_size(*key) for key in steps}
            self.dt = np.array([steps[key] for key in zip(loops, disturbances)])
        else:
            self.dt = _positive_array(dt, N, "dt")
        self._thin_layers_as_relays(controllers)
        sig0 = np.einsum("ij,ij->i", self.C, self.X[:, :n])
        modes = [initial_mode(c, s) for c, s in zip(controllers, sig0)]
        # a layer integrated as the relay (thin) has no in-layer mode 0
        modes = [(1 if s >= 0 else -1) if m == 0 and self.ctrl[i, C_EPS] == 0 else m
                 for i, (m, s) in enumerate(zip(modes, sig0))]
        self.modes = np.array(modes, dtype=np.int64)
        self.marks = np.zeros((N, 2))
        self.marks[:, layout.K_TMARK] = -1e300
        self.t = np.zeros(N)
        self.diverged = np.zeros(N, dtype=bool)

    def _thin_layers_as_relays(self, controllers) -> None:
        r"""A boundary layer crossed in under :data:`THIN_LAYER_FRACTION` of a step (crossing time
        :math:`2\varepsilon/(A\omega)` at the relay's HB amplitude and frequency) is integrated as its
        limit, the ideal relay: no RK4 step resolves the in-layer gain :math:`M/\varepsilon`, and
        the layer's effect on the chattering is of relative order :math:`\varepsilon/A < 10^{-3}\omega h/2`."""
        crossover = {}  # one harmonic balance per distinct loop
        for i, c in enumerate(controllers):
            eps = getattr(c, "boundary_layer", 0.0)
            if not eps:
                continue
            if self.loops[i] not in crossover:
                crossover[self.loops[i]] = phase_crossover(self.loops[i])
            w = crossover[self.loops[i]]
            if w is None:
                continue
            A = 4 * c.M * abs(self.loops[i].W(1j * w)) / math.pi
            if 2 * eps / (A * w) < THIN_LAYER_FRACTION * self.dt[i]:
                self.ctrl[i, C_EPS] = 0.0

    def _write_realization(self, i: int, r, bounds=None) -> None:
        k = r.n
        self.A[i], self.Bu[i], self.Bf[i], self.C[i], self.Cu[i] = 0.0, 0.0, 0.0, 0.0, 0.0
        self.A[i, :k, :k] = r.A
        self.Bu[i, :k], self.Bf[i, :k], self.C[i, :k], self.Cu[i, :k] = r.Bu, r.Bf, r.C, r.Cu
        self.Du[i] = r.Du
        # kernel row layout; the padding is unread
        self.state_bounds[i, :k + 1] = r.state_bounds(self.bound) if bounds is None else bounds

    # ------------------------------------------------------------------ controllers
    def set_controllers(self, controllers, index=None) -> None:
        """Replace the controllers of all loops (or of ``index``) from the next advance on.

        The integrator state ``v`` is kept: a change of gains is bumpless."""
        idx = range(self.N) if index is None else np.atleast_1d(index)
        controllers = _broadcast(controllers, len(idx), "controllers")
        for j, i in enumerate(idx):
            self.ctrl[i] = controller_row(controllers[j])

    @staticmethod
    def controller_rows(sta, k1, k2, M) -> np.ndarray:
        """Kernel rows, vectorised: super-twisting (rho = 1/2) with gains ``k1, k2`` where ``sta``,
        the ideal relay with gain ``M`` elsewhere (the other family's gains are ignored)."""
        sta = np.asarray(sta, dtype=bool)
        rows = np.where(sta[:, None], _STA_ROW, _FOSMC_ROW)
        rows[:, C_K1] = np.where(sta, k1, 0.0)
        rows[:, C_K2] = np.where(sta, k2, 0.0)
        rows[:, C_M] = np.where(sta, 0.0, M)
        return rows

    def set_gains(self, index, sta, k1, k2, M) -> np.ndarray:
        """Set the rows ``index`` to :meth:`controller_rows` ``(sta, k1, k2, M)``; returns the rows.

        A loop that runs the relay has its integrator ``v`` set to 0 (the kernel's ``u`` includes
        ``v`` and a relay has none); a loop entering STA afterwards starts its integrator from 0."""
        idx = np.atleast_1d(np.asarray(index, dtype=np.int64))
        rows = self.controller_rows(sta, k1, k2, M)
        self.X[idx[~np.asarray(sta, dtype=bool)], -1] = 0.0
        self.ctrl[idx] = rows
        return rows

    # ------------------------------------------------------------------ loops and disturbances
    def set_disturbances(self, index, alpha, Omega, phase) -> None:
        """Disturbance parameters ``alpha sin(Omega t + phase)`` of rows ``index`` (vectorised)."""
        idx = np.atleast_1d(np.asarray(index, dtype=np.int64))
        self.dist[idx, 0], self.dist[idx, 1], self.dist[idx, 2] = alpha, Omega, phase
        for i in idx:
            self.disturbances[i] = Disturbance(*self.dist[i])

    def replace_loops(self, index, loops, dt) -> None:
        r"""New loops (each of the state dimension of the one it replaces) for rows ``index``, with
        the state mapped so that :math:`\sigma` and its first :math:`n-1` derivatives of the free
        response are continuous: :math:`O_{new} X_{new} = O_{old} X_{old}` with the observability
        matrix :math:`O = [C; CA; \dots; CA^{n-1}]`; ``v``, the time and the markers are kept."""
        idx = np.atleast_1d(np.asarray(index, dtype=np.int64))
        loops = _broadcast(loops, len(idx), "loops")
        dt = _positive_array(dt, len(idx), "dt")
        rs = _realize_each(loops)
        for j, (i, r) in enumerate(zip(idx.tolist(), rs)):
            if r.n != int(self.nx[i]):
                raise ValueError(f"loops[{j}] has {r.n} states; the loop it replaces has {int(self.nx[i])}")
        for k in sorted({r.n for r in rs}):  # the rows of one state dimension in one stacked solve
            J = [j for j, r in enumerate(rs) if r.n == k]
            rows = idx[J]
            O_old = observability(self.C[rows, :k], self.A[rows, :k, :k])
            O_new = observability(np.stack([rs[j].C for j in J]), np.stack([rs[j].A for j in J]))
            self.X[rows, :k] = np.linalg.solve(O_new, np.matmul(O_old, self.X[rows, :k, None]))[..., 0]
        for j, i in enumerate(idx.tolist()):
            self._write_realization(i, rs[j])
            self.loops[i], self.realizations[i] = loops[j], rs[j]
        self.dt[idx] = dt

    def assign(self, rows, sub: LoopBatch) -> None:
        """Rows ``rows`` of this batch become the loops of ``sub`` (``len(rows) == sub.N``, states
        no larger than this batch's): every per-loop array, the state and the time included."""
        idx = np.atleast_1d(np.asarray(rows, dtype=np.int64))
        if idx.shape != (sub.N,) or sub.n > self.n:
            raise ValueError(f"rows must be {sub.N} indices and sub's loops at most {self.n} states, "
                             f"got {idx.shape} and {sub.n}")
        for name in _PER_LOOP_LISTS:
            lst = getattr(self, name)
            for j, i in enumerate(idx):
                lst[i] = getattr(sub, name)[j]
        for name in _PER_LOOP_ARRAYS:
            getattr(self, name)[idx] = getattr(sub, name)
        k = sub.n
        for name in ("A", "Bu", "Bf", "C", "Cu", "X", "state_bounds"):
            getattr(self, name)[idx] = 0.0
        self.A[idx, :k, :k] = sub.A
        for name in ("Bu", "Bf", "C", "Cu"):
            getattr(self, name)[idx, :k] = getattr(sub, name)
        self.X[idx, :k] = sub.X[:, :k]
        self.X[idx, -1] = sub.X[:, -1]
        self.state_bounds[idx, :k + 1] = sub.state_bounds

    # ------------------------------------------------------------------ running
    @property
    def sigma(self) -> np.ndarray:
        return np.einsum("ij,ij->i", self.C, self.X[:, :self.n])
    def advance(self, duration, measure_from=0.0, record_every: int = 0, first_harmonic: bool = True,
                metrics: bool = True, threads: int | None = None, event_rtol: float = layout.NEWTON_RTOL):
        """Advance every loop by ``duration`` (rounded to whole steps), measuring from
        ``measure_from`` after the current time. Returns a dict of metric arrays (see
        :func:`~chatter_gym.sim.metrics.chattering_metrics`) and, if ``record_every``, the record
        ``(N, R, 4)`` = [t, sigma, u, ubar] as ``"record"``. Diverged loops stay frozen.
        ``first_harmonic=False`` skips its projection (``first_harmonic`` and
        ``power_first_harmonic`` are then 0), which saves its two accumulators at every RK stage.
        ``metrics=False`` returns only ``"diverged"`` (and ``"record"``): for callers that read the
        end state alone (shooting), the metrics' post-processing is most of a short call's cost.
        ``threads`` asks for up to that many numba threads for this call (default: the rule of
        :mod:`chatter_gym.sim.threads`, one thread unless asked); the bits are the same either way.
        ``event_rtol``: Newton on each event's time stops at an update below this fraction of its
        sub-step (default 1e-13: the event to rounding; at most :data:`MAX_EVENT_RTOL`). A looser one
        saves Newton's last, confirming re-integrations of a switch; the env takes 1e-9
        (docs/simulation.md, "The env's event tolerance")."""
        if not (isinstance(event_rtol, (int, float)) and 0.0 < event_rtol <= MAX_EVENT_RTOL):
            raise ValueError(f"event_rtol must be a number in (0, {MAX_EVENT_RTOL:g}], got {event_rtol!r}")
        duration = _per_loop(duration, self.N)
        ratio = np.where(self.diverged, 0.0, np.maximum(np.rint(duration / self.dt), 0.0))
        if not np.all(ratio <= MAX_STEPS_PER_ADVANCE):  # also NaN: never cast garbage to int64
            i = int(np.argmax(~(ratio <= MAX_STEPS_PER_ADVANCE)))
            raise ValueError(f"duration / dt = {duration[i]:.3g} / {self.dt[i]:.3g} is {ratio[i]:.3g} steps in one "
                             f"advance; at most {MAX_STEPS_PER_ADVANCE:.0e} (raise dt or advance in parts)")
        nsteps = ratio.astype(np.int64)
        tmeas = self.t + _per_loop(measure_from, self.N)
        R = int(nsteps.max() // record_every + 1) if record_every > 0 else 1
        rec = np.full((self.N, R, 4), np.nan)
        met = np.zeros((self.N, layout.N_METRICS))
        args = (self.X, self.modes, self.marks, self.A, self.Bu, self.Bf, self.C, self.Cu, self.Du, self.ctrl,
                self.dist, self.t.copy(), self.dt, nsteps, tmeas, self.state_bounds, rec, int(record_every), met,
                self.nx, bool(first_harmonic), float(event_rtol))
        # the kernel compiled with the paths these loops take alone (the same bits, a shorter first
        # compile), on one thread or the pool (:mod:`chatter_gym.sim.threads`; the same bits either way)
        serial, pool, paths = kernels(self.nx)
        run_kernel(serial, pool, args + paths, nsteps, self.ctrl[:, C_K1] > 0, PARALLEL_MIN_STEPS,
                   threads=threads)
        div = met[:, layout.M_DIVERGED] != 0
        self.t = np.where(div, met[:, layout.M_TDIV], self.t + nsteps * self.dt)
        self.diverged |= div
        out = chattering_metrics(dict(zip(layout.METRIC_COLUMNS, met.T))) if metrics else {}
        out["diverged"] = self.diverged.copy()
        if record_every > 0:
            out["record"] = rec
        return out
