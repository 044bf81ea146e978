r"""The flow map of a loop, evaluated by the simulation kernel (:class:`~chatter_gym.sim.batch.LoopBatch`).

Everything in :mod:`chatter_gym.orbits` sees the loop only through :class:`LoopFlow`: the physics
stays written once, in the kernel. A *point* of the loop is :math:`z = (x, v)` with :math:`x` the
linear state in *reference coordinates* (the balanced canonical coordinates of a reference loop,
fixed for a whole continuation so that :math:`z` moves continuously while a plant coefficient or
:math:`\mu` changes), :math:`v` the super-twisting integrator (present only when :math:`k_2 > 0`),
and the discrete *mode* of the controller (see :mod:`chatter_gym.sim._kernel`).

:meth:`LoopFlow.advance` runs K copies of the loop from K points for K durations in ONE kernel call,
each with ``steps`` RK4 steps of ``duration / steps``: the last step lands exactly on the duration,
and the event-located kernel stays 4th order across switches, so halving the step shows the
convergence of everything computed from it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..sim.batch import LoopBatch
from ..params import Disturbance, Loop, SuperTwisting
from ..sim.realization import realize

__all__ = ["LoopFlow", "FlowOutput", "PeriodRecording", "advance_rows"]


@dataclass(frozen=True)
class FlowOutput:
    """End points ``z (K, d)``, end modes ``(K,)``, the kernel's metric arrays, the divergence flags
    and the time of each row's last up marker (the switch into mode +1; before the first: < -1e299),
    located by the kernel's event search."""

    z: np.ndarray
    modes: np.ndarray
    metrics: dict
    diverged: np.ndarray
    last_up_marker: np.ndarray


#: Column of LoopBatch.marks that holds the time of the last up marker ([t_mark, t_prev]).
_T_MARK = 0


class LoopFlow:
    """Flow map of one loop and controller (and disturbance) on points ``z = (x, v)``.

    ``reference`` is the loop whose balanced canonical coordinates ``z`` is written in (default:
    ``loop`` itself). Two flows with the same reference share the meaning of ``z``.
    """

    def __init__(self, loop: Loop, controller, disturbance: Disturbance | None = None, *,
                 reference: Loop | None = None):
        self.loop, self.controller = loop, controller
        self.disturbance = disturbance or Disturbance()
        r = realize(loop)
        ref = realize(reference) if reference is not None else r
        if ref.n != r.n:
            raise ValueError(f"reference loop has {ref.n} states, the loop {r.n}")
        self.n = r.n
        self.has_v = isinstance(controller, SuperTwisting) and controller.k2 > 0
        self.d = self.n + int(self.has_v)
        # canonical = T_ref diag scaling of z; LoopBatch.state0 takes canonical coordinates
        self._to_canonical = ref.T
        self._from_canonical = np.linalg.inv(ref.T)
        self._r = r
        # reference-coordinate matrices (for initial guesses only: the dynamics stay in the kernel)
        S = np.linalg.solve(ref.T, r.T)  # z = S x_batch
        self.A = S @ r.A @ np.linalg.inv(S)
        self.Bu, self.C = S @ r.Bu, r.C @ np.linalg.inv(S)
        # z -> the batch's balanced state and back (LoopBatch takes canonical coordinates: r.T x_batch)
        self._z_to_x = np.linalg.solve(r.T, ref.T)
        self._x_to_z = self._from_canonical @ r.T
        # a boundary layer's kernel row depends on the step (thin layers run as the relay): no reuse
        self._layer = getattr(controller, "boundary_layer", 0.0) > 0
        #: rows of the flow's batch: a central-difference Jacobian, a metrics run and a residual (the
        #: end of a level, orbits.levels.close_level); larger calls build a batch of their own
        self.max_rows = 2 * self.d + 5
        self._batch = None

    def sigma(self, z: np.ndarray) -> np.ndarray:
        return np.asarray(z)[..., :self.n] @ self.C

    def advance(self, z, modes, durations, steps, *, measure=False, record_every: int = 0) -> FlowOutput:
        """Advance K copies from ``z (K, d)`` in ``modes (K,)`` by ``durations (K,)`` with ``steps``
        steps each (one number, or one per row), from time 0 (the disturbance's own phase).
        ``measure``: stream the chattering metrics from the start, for every row or (a boolean per
        row) for some (else the accumulators stay idle and ``metrics`` holds only ``"diverged"`` and any
        ``"record"``)."""
        z = np.atleast_2d(np.asarray(z, dtype=float))
        K, n = z.shape[0], self.n
        if self._layer or K > self.max_rows:
            return advance_rows([self] * K, z, modes, durations, steps, measure=measure, record_every=record_every)
        durations = _check_rows(z, durations)
        b = self._restart(z, modes, durations / steps)
        dur = np.zeros(self.max_rows)  # rows beyond K take no step
        dur[:K] = durations
        any_measure = bool(np.any(measure))
        m = b.advance(dur, measure_from=_measure_from(measure, K, self.max_rows),
                      first_harmonic=any_measure, record_every=record_every, metrics=any_measure)
        out = np.empty_like(z)
        out[:, :n] = b.X[:K, :n] @ self._x_to_z.T
        if self.has_v:
            out[:, n] = b.X[:K, n]
        metrics = {k: v[:K] for k, v in m.items()}
        return FlowOutput(out, b.modes[:K].copy(), metrics, b.diverged[:K].copy(), b.marks[:K, _T_MARK].copy())

    def _restart(self, z, modes, dt):
        """The flow's own batch (built once: a LoopBatch costs more than most shooting calls), its first
        K rows set to start from ``z`` in ``modes`` at time 0 with steps ``dt``."""
        K, n = z.shape[0], self.n
        if self._batch is None:
            self._batch = LoopBatch([self.loop] * self.max_rows, [self.controller] * self.max_rows,
                                    [self.disturbance] * self.max_rows, dt=1.0)
            self._marks0 = self._batch.marks[0].copy()
        b = self._batch
        b.dt[:K] = dt
        b.X[:K, :n] = z[:, :n] @ self._z_to_x.T
        b.X[:K, n] = z[:, n] if self.has_v else 0.0
        b.modes[:K] = modes
        b.marks[:] = self._marks0
        b.t[:] = 0.0
        b.diverged[:] = False
        return b


class PeriodRecording:
    """One period of an orbit, recorded at every step, run when ``OrbitResult.trajectory`` is first
    read (plots): recording keeps the kernel from merging the two steps around an STA switch (which
    moves the metrics by ~1e-7), so it is a run of its own, and most callers never read it.
    ``flow``: a :class:`LoopFlow`, or ``(loop, controller)`` to build one only then (the closed form
    has none, and building one costs more than its orbit)."""

    def __init__(self, flow, z, mode: int, T: float, steps_per_period: int):
        self.flow, self.z, self.mode, self.T, self.spp = flow, np.array(z), int(mode), float(T), int(steps_per_period)

    def __call__(self) -> dict:
        flow = self.flow if isinstance(self.flow, LoopFlow) else LoopFlow(*self.flow)
        rec = flow.advance(self.z[None], [self.mode], self.T, self.spp, record_every=1).metrics["record"][0]
        rec = rec[np.isfinite(rec[:, 0])]
        return {"t": rec[:, 0], "sigma": rec[:, 1], "u": rec[:, 2], "ubar": rec[:, 3]}


def advance_rows(flows, z, modes, durations, steps: int, *, measure: bool = False,
                 record_every: int = 0) -> FlowOutput:
    """:meth:`LoopFlow.advance` with a flow per row (loops of one family at different parameters, all
    written in the same reference coordinates): still ONE kernel call."""
    z = np.atleast_2d(np.asarray(z, dtype=float))
    K = z.shape[0]
    f0 = flows[0]
    if len(flows) != K or any(f.d != f0.d for f in flows):
        raise ValueError("one flow per row, all of the same dimension")
    durations = _check_rows(z, durations)
    n = f0.n
    state0 = np.stack([f._to_canonical @ z[i, :n] for i, f in enumerate(flows)])
    v0 = z[:, n] if f0.has_v else 0.0
    batch = LoopBatch([f.loop for f in flows], [f.controller for f in flows], [f.disturbance for f in flows],
                      dt=durations / steps, state0=state0, v0=v0)
    modes = np.asarray(modes, dtype=np.int64)
    if np.any(batch.modes != modes):
        # only a relay with hysteresis has a mode that sigma does not determine (LoopBatch takes the
        # mode from sigma's side): the discrete part of the point, set as the brief of issue 13 says
        batch.modes[:] = modes
    any_measure = bool(np.any(measure))
    m = batch.advance(durations, measure_from=_measure_from(measure, K, K), first_harmonic=any_measure,
                      record_every=record_every, metrics=any_measure)
    out = np.empty_like(z)
    for i, f in enumerate(flows):
        out[i, :n] = f._from_canonical @ (f._r.T @ batch.X[i, :n])  # balanced -> canonical -> z
    if f0.has_v:
        out[:, n] = batch.X[:, n]
    return FlowOutput(out, batch.modes.copy(), m, batch.diverged.copy(), batch.marks[:, _T_MARK].copy())


def _measure_from(measure, K: int, rows: int):
    """LoopBatch's ``measure_from`` for ``rows`` rows: 0 (from the start) where ``measure``, never elsewhere
    (the rows beyond K take no step)."""
    if np.ndim(measure) == 0:
        return 0.0 if measure else np.inf
    out = np.full(rows, np.inf)
    out[:K][np.asarray(measure, dtype=bool)] = 0.0
    return out


def _check_rows(z: np.ndarray, durations) -> np.ndarray:
    durations = np.asarray(durations, dtype=float)
    if durations.shape != (z.shape[0],):
        durations = np.broadcast_to(durations, (z.shape[0],))
    # one reduction each (this runs at every shooting call): min > 0 is False for NaN too
    if not (durations.min() > 0 and np.isfinite(z.sum())):
        if not (np.all(durations > 0) and np.all(np.isfinite(z))):
            raise ValueError("durations must be > 0 and z finite")
    return durations
