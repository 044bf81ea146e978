r"""Batched evaluation of the registry: every HB value, then all simulations in as few kernel runs
as possible.

* ``steady`` specs (undisturbed loops: 000 Tables II, III, V and 002) go into **one**
  :func:`~chatter_gym.sim.simulate_batch` call (its transient criterion: two consecutive
  windows agree to 1e-7).
* ``limsup`` specs (the disturbed loops of 000 Tables I and IV) go into **one**
  :class:`~chatter_gym.sim.LoopBatch`. With a disturbance the motion is in general
  quasi-periodic, so sup|sigma| over one window is not a steady number: it wanders from window to
  window (e.g. by 40% at mu*Omega = 0.1 for STA). After a warm-up we measure ``LIMSUP_WINDOWS``
  windows of :func:`~chatter_gym.sim.window_length` (20 chattering periods rounded up to whole
  disturbance periods) and report the sup over all of them (an estimate of lim sup |sigma|, the
  "accuracy" of the output) together with the smallest per-window sup (how much a shorter run could
  have reported instead).
* ``output="x1"`` specs (002 Table I's "plant output") need the waveform and run separately with a
  recorded trajectory.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..params import Disturbance
from ..sim import LoopBatch, simulate, simulate_batch, step_size, window_length
from .cells import Cell, decide

__all__ = ["LimsupResult", "evaluate", "run_limsup", "x1_amplitude", "LIMSUP_WINDOWS", "WARMUP"]

#: Measurement windows of a disturbed run (each >= 20 chattering periods and >= 1 disturbance period).
LIMSUP_WINDOWS = 30
#: Warm-up: at least this many seconds (the FOSMC reaching time from sigma0 = 1 is
#: |sigma0|/(M - alpha) = 10 s for M = 1.1, alpha = 1) and at least 10 disturbance periods.
WARMUP = 12.0


@dataclass(frozen=True)
class LimsupResult:
    """sup|sigma| over ``windows`` windows of length ``window`` (``amplitude``), the smallest and the
    last per-window sup, and frequency/power of the last window."""

    amplitude: float
    window_min: float
    last: float
    frequency: float
    power: float
    windows: int
    window: float
    warmup: float
    dt: float


def run_limsup(specs, windows: int = LIMSUP_WINDOWS) -> list[LimsupResult]:
    """All disturbed runs in one :class:`LoopBatch`, one kernel call per window for all of them."""
    loops = [s.loop for s in specs]
    dists = [s.disturbance or Disturbance() for s in specs]
    dt = np.array([step_size(lp, d) * s.dt_factor for lp, d, s in zip(loops, dists, specs)])
    batch = LoopBatch(loops, [s.controller for s in specs], dists, [s.x0 for s in specs], dt=dt)
    W = np.array([window_length(lp, d) for lp, d in zip(loops, dists)])
    Td = np.array([2 * math.pi / d.Omega if d.alpha > 0 else 0.0 for d in dists])
    warm = np.maximum(WARMUP, 10 * Td)
    warm = np.ceil(warm / W) * W  # whole windows: the disturbance phase at each window start is 0
    batch.advance(warm, measure_from=np.inf)
    sups = np.zeros((len(specs), windows))
    for k in range(windows):
        m = batch.advance(W)
        sups[:, k] = m["amplitude"]
    return [LimsupResult(float(sups[i].max()), float(sups[i].min()), float(sups[i, -1]),
                         float(m["frequency"][i]), float(m["power"][i]), windows, float(W[i]),
                         float(warm[i]), float(dt[i])) for i in range(len(specs))]


def x1_amplitude(spec) -> float:
    r"""sup|x1| of the steady periodic motion, x1 = sigma/(s+1) (002 Example 1: y = x1 + x2 = x1 + x1').

    One period of the recorded sigma, cut at two consecutive upward zero crossings, is resampled
    uniformly and filtered harmonic by harmonic by 1/(jk omega + 1) (exact for a periodic signal)."""
    dt = step_size(spec.loop) * spec.dt_factor
    r = simulate(spec.loop, spec.controller, x0=spec.x0, dt=dt, record_every=1)
    t, s = r.trajectory["t"], r.trajectory["sigma"]
    up = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    if up.size < 3:
        raise ValueError("spec: the loop does not oscillate; x1 amplitude undefined")
    tz = [t[i] - s[i] * (t[i + 1] - t[i]) / (s[i + 1] - s[i]) for i in up[-3:-1]]
    n = 4096
    tt = np.linspace(tz[0], tz[1], n, endpoint=False)
    c = np.fft.rfft(np.interp(tt, t, s))
    w = 2 * math.pi / (tz[1] - tz[0])
    x1 = np.fft.irfft(c / (1j * w * np.arange(c.size) + 1.0), n)
    return float(np.max(np.abs(x1)))


def _quantity(result, quantity: str) -> float:
    return float(getattr(result, quantity))


def simulate_specs(kind: str, specs: list) -> list:
    """The results of ``specs`` of one ``kind`` (a batch group of :func:`evaluate`): the pure task
    that the execution layer runs. A spec's result does not depend on the other specs of its
    batch (the kernel advances each loop on its own), so any split into tasks gives the same bits."""
    if not specs:
        return []
    if kind == "steady":
        dt = [step_size(s.loop, s.disturbance) * s.dt_factor for s in specs]
        return simulate_batch([s.loop for s in specs], [s.controller for s in specs],
                              [s.disturbance or Disturbance() for s in specs], [s.x0 for s in specs], dt=dt)
    if kind == "fixed":
        return simulate_batch([s.loop for s in specs], [s.controller for s in specs], None, [s.x0 for s in specs],
                              dt=[step_size(s.loop) * s.dt_factor for s in specs], t_final=specs[0].t_final)
    if kind == "limsup":
        return run_limsup(specs)
    if kind == "x1":
        return [x1_amplitude(s) for s in specs]
    raise ValueError(f"kind must be steady, fixed, limsup or x1, got {kind!r}")


def _groups(specs) -> list[tuple[str, list]]:
    steady = [s for s in specs if s.kind == "steady" and s.output == "sigma" and s.t_final is None]
    fixed: dict[float, list] = {}
    for s in specs:
        if s.kind == "steady" and s.output == "sigma" and s.t_final is not None:
            fixed.setdefault(s.t_final, []).append(s)
    return ([("steady", steady)] + [("fixed", g) for g in fixed.values()]
            + [("limsup", [s for s in specs if s.kind == "limsup"]), ("x1", [s for s in specs if s.output == "x1"])])


def evaluate(cells: list[Cell], executor=None) -> list[Cell]:
    """Compute the HB and simulated value of every cell (batched) and decide its status.

    ``executor`` (:mod:`chatter_gym.execution`): the simulations run as tasks there, each batch
    group split into one chunk per worker (identical results); default: in this process."""
    for c in cells:
        c.hb_value = None if c.hb is None else c.hb()
    specs: dict[tuple, object] = {}
    for c in cells:
        for spec in ([c.sim] if c.sim is not None else []) + list(c.extra_sims.values()):
            specs.setdefault(spec.key(), spec)
    n = 1 if executor is None else executor.n_workers
    tasks = [(kind, group[i::n]) for kind, group in _groups(list(specs.values())) for i in range(n) if group[i::n]]
    outputs = (executor.map(simulate_specs, tasks) if executor is not None
               else [simulate_specs(*t) for t in tasks])
    results: dict[tuple, object] = {s.key(): r for (_, group), res in zip(tasks, outputs) for s, r in zip(group, res)}
    for c in cells:
        if c.sim is not None:
            c.sim_result = results[c.sim.key()]
            c.sim_value = (c.sim_result if isinstance(c.sim_result, float)
                           else _quantity(c.sim_result, c.quantity))
        c.extra_results = {k: results[s.key()] for k, s in c.extra_sims.items()}
        decide(c)
    return cells
