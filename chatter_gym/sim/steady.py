r"""Steady-state chattering by simulation: :func:`simulate` and :func:`simulate_batch`.

Transient criterion
-------------------
The run is cut into *windows* of equal length :math:`W` (:func:`window_length`: at least
``periods`` predicted chattering periods and, with a disturbance, a whole number of its periods).
After a warm-up window, windows are measured one after the other; the transient is over when two
consecutive windows agree in amplitude, frequency and power to ``rtol`` (default ``1e-7`` without
disturbance; with one the motion is in general only quasi-periodic and ``1e-3`` is used).
The reported metrics are those of the last window, whole periods only
(:mod:`chatter_gym.sim.metrics`).  With an explicit ``t_final`` the run is exactly ``[0, t_final]`` and
the last window ``[t_final - W, t_final]`` (``W <= t_final / 2``) is measured; ``steady`` then says
whether it agreed with the window before it.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..params import Disturbance, Loop
from ..validation import check_int, real_array
from . import budget
from .batch import LoopBatch, _broadcast
from .budget import MAX_REFINEMENTS, UnresolvedStepWarning, check_budget, flag_unresolved, refined_dt
from .metrics import METRIC_KEYS
from .stepsize import chattering_period_estimate

__all__ = ["SimulationResult", "simulate", "simulate_batch", "window_length", "DEFAULT_X0", "UnresolvedStepWarning"]

#: Default initial sigma (actuator at rest): any sigma0 != 0 starts the oscillation; 1 is outside
#: the chattering amplitude of every table case, so the run also shows the convergence to it.
DEFAULT_X0 = 1.0


@dataclass(frozen=True)
class SimulationResult:
    """Steady-state chattering measured in simulation (definitions: :mod:`chatter_gym.sim.metrics`)."""

    amplitude: float
    half_peak_to_peak: float
    first_harmonic: float
    frequency: float
    power: float
    power_first_harmonic: float
    power_window: float
    n_periods: int
    t_final: float
    dt: float
    window: float
    steady: bool
    diverged: bool
    zeno_steps: int
    oscillating: bool
    #: whether the step resolves the run (``chatter_gym.sim.budget``): False only with a fixed dt
    resolved: bool = True
    #: steps per measured chattering period (None without an oscillation)
    steps_per_period: float | None = None
    trajectory: dict[str, np.ndarray] | None = field(default=None, repr=False, compare=False)

    def to_dict(self, trajectory: bool = False) -> dict[str, Any]:
        d = asdict(self)
        traj = d.pop("trajectory")
        if trajectory and traj is not None:
            d["trajectory"] = {k: v.tolist() for k, v in traj.items()}
        return d


def window_length(loop: Loop, disturbance: Disturbance | None, periods: int = 20) -> float:
    """Measurement window: ``periods`` estimated chattering periods, rounded up to a whole number of
    disturbance periods when there is a disturbance."""
    w = periods * chattering_period_estimate(loop)
    if disturbance is not None and disturbance.alpha > 0:
        Td = 2 * math.pi / disturbance.Omega
        w = math.ceil(w / Td - 1e-9) * Td
    return w


def _result(m: dict, i: int, *, t_final, dt, window, steady, record=None) -> SimulationResult:
    vals = {k: float(m[k][i]) for k in METRIC_KEYS}
    return SimulationResult(**vals, n_periods=int(m["n_periods"][i]), t_final=float(t_final), dt=float(dt),
                            window=float(window), steady=bool(steady), diverged=bool(m["diverged"][i]),
                            zeno_steps=int(m["zeno_steps"][i]), oscillating=bool(m["oscillating"][i]),
                            trajectory=record)


def _agree(a: dict, b: dict, i: int, rtol: float) -> bool:
    for k in ("amplitude", "frequency", "power"):
        x, y = a[k][i], b[k][i]
        if not (abs(x - y) <= rtol * max(abs(x), abs(y), 1e-300)):
            return False
    return bool(a["oscillating"][i] and b["oscillating"][i])


def _check_args(dt, t_final, periods, rtol, max_windows, record_every):
    periods = check_int("periods", periods, 2)
    max_windows = check_int("max_windows", max_windows, 1)
    record_every = check_int("record_every", record_every, 0)
    if rtol is not None:
        r = real_array("rtol", rtol)
        if r.ndim or not (math.isfinite(float(r)) and 0 < float(r) < 1):
            raise ValueError(f"rtol must be a number in (0, 1), got {rtol!r}")
    if dt is not None:
        real_array("dt", dt)
    if t_final is not None:
        real_array("t_final", t_final)
    return periods, max_windows, record_every


def simulate_batch(loops, controllers, disturbances=None, x0=DEFAULT_X0, *, dt=None, t_final=None,
                   periods: int = 20, rtol: float | None = None, max_windows: int = 200,
                   record_every: int = 0, state0=None, force: bool = False, progress=None) -> list[SimulationResult]:
    """Steady-state chattering of N loops in one batched run (see the module docstring).

    ``loops``, ``controllers``, ``disturbances`` and ``x0`` broadcast to a common length N. All N
    loops advance together in one kernel call per window; loops already steady are frozen.
    ``record_every`` > 0 returns the last window's trajectory sampled every that many steps.

    The run is estimated up front and refused beyond the step budget unless ``force``; after it,
    the step is checked against the measured chattering period and refined automatically where
    ``dt`` is automatic (``resolved = False`` and a warning where ``dt`` is fixed): see
    :mod:`chatter_gym.sim.budget`. ``progress(done, total)`` (seconds of simulated time, over all
    loops) is called between kernel calls.
    """
    periods, max_windows, record_every = _check_args(dt, t_final, periods, rtol, max_windows, record_every)
    batch = LoopBatch(loops, controllers, disturbances, x0, dt=dt, state0=state0)
    res = _run(batch, t_final, periods, rtol, max_windows, record_every, force, progress)
    if dt is not None:
        return [flag_unresolved(r, batch.loops[i]) for i, r in enumerate(res)]
    for _ in range(MAX_REFINEMENTS):
        redo = [i for i, r in enumerate(res) if refined_dt(r, batch.loops[i]) is not None]
        if not redo:
            break
        ctrls = _broadcast(controllers, batch.N, "controllers")
        x0s = np.broadcast_to(np.asarray(x0, dtype=float), (batch.N,))
        sub = LoopBatch([batch.loops[i] for i in redo], [ctrls[i] for i in redo],
                        [batch.disturbances[i] for i in redo], x0s[redo],
                        dt=[refined_dt(res[i], batch.loops[i]) for i in redo],
                        state0=None if state0 is None else [state0[i] for i in redo])
        for i, r in zip(redo, _run(sub, None if t_final is None else np.broadcast_to(t_final, (batch.N,))[redo],
                                   periods, rtol, max_windows, record_every, force, progress)):
            res[i] = r
    return [flag_unresolved(r, batch.loops[i], warn=False) for i, r in enumerate(res)]


def _advance_chunked(batch: LoopBatch, duration: np.ndarray, progress, clock) -> None:
    """Advance unmeasured time in kernel calls of at most ``MAX_STEPS_PER_CALL`` steps each."""
    left = np.asarray(duration, dtype=float).copy()
    chunk = budget.MAX_STEPS_PER_CALL * batch.dt
    while np.any(left > 0):
        step = np.minimum(left, chunk)
        batch.advance(step, measure_from=np.inf)
        left = np.where(batch.diverged, 0.0, left - step)
        clock(float(step.sum()))


def _run(batch, t_final, periods, rtol, max_windows, record_every, force, progress) -> list[SimulationResult]:
    N = batch.N
    W = np.array([window_length(lp, d, periods) for lp, d in zip(batch.loops, batch.disturbances)])
    has_dist = np.array([d.alpha > 0 for d in batch.disturbances])
    tol = np.where(has_dist, 1e-3, 1e-7) if rtol is None else np.full(N, float(rtol))
    if t_final is not None:
        try:
            tf = np.broadcast_to(real_array("t_final", t_final), (N,))
        except ValueError:
            raise ValueError(f"t_final must be one real number or one per loop, got {t_final!r}") from None
        if not np.all((tf > 0) & np.isfinite(tf)):
            raise ValueError(f"t_final must be finite and > 0, got {t_final!r}")
        W = np.minimum(W, tf / 2)
        total = tf
    else:
        total = 3 * W  # warm-up and two windows: the least a convergence run takes
    for i in range(N):
        check_budget(window=W[i], dt=batch.dt[i], total=total[i], force=force,
                     what="t_final" if t_final is not None else "simulate")
    done_time = [0.0]
    grand = float(np.sum(total))

    def clock(seconds: float) -> None:
        done_time[0] += seconds
        if progress is not None:
            progress(done_time[0], max(grand, done_time[0]))

    if t_final is not None:
        lead = tf - 2 * W
        if np.any(lead > 0):
            _advance_chunked(batch, np.maximum(lead, 0.0), progress, clock)
        prev = batch.advance(W)
        clock(float(W.sum()))
        last = batch.advance(W, record_every=record_every)
        clock(float(W.sum()))
        steady = [_agree(prev, last, i, tol[i]) for i in range(N)]
        return [_result(last, i, t_final=batch.t[i], dt=batch.dt[i], window=W[i], steady=steady[i],
                        record=_record(last, i) if record_every else None) for i in range(N)]
    batch.advance(W, measure_from=np.inf)  # warm-up
    prev = batch.advance(W)
    clock(float(2 * W.sum()))
    done = np.zeros(N, dtype=bool)
    final: list[SimulationResult | None] = [None] * N
    spent = 3 * W / batch.dt  # steps so far (warm-up, first window) plus the next one
    for _ in range(max_windows):
        active = ~done & ~batch.diverged
        if not active.any() or (not force and np.any(spent[active] > budget.MAX_STEPS)):
            break  # budget spent: the result so far, flagged steady=False (module budget)
        spent = spent + W / batch.dt
        cur = batch.advance(np.where(active, W, 0.0), record_every=record_every)
        clock(float(W[active].sum()))
        for i in np.flatnonzero(active):
            ok = _agree(prev, cur, i, tol[i])
            stopped = not (cur["oscillating"][i] or prev["oscillating"][i]) and _still(prev, cur, i)
            if ok or batch.diverged[i] or stopped:
                done[i] = True
                final[i] = _result(cur, i, t_final=batch.t[i], dt=batch.dt[i], window=W[i], steady=ok,
                                   record=_record(cur, i) if record_every else None)
        prev = {k: np.where(active, cur[k], prev[k]) if k != "record" else cur[k] for k in cur}
    for i in range(N):
        if final[i] is None:
            final[i] = _result(prev, i, t_final=batch.t[i], dt=batch.dt[i], window=W[i], steady=False,
                               record=_record(prev, i) if record_every and "record" in prev else None)
    return final  # type: ignore[return-value]


def _still(prev: dict, cur: dict, i: int) -> bool:
    """A loop that has stopped oscillating and whose amplitude no longer changes has converged
    (to an equilibrium or an ideal sliding mode)."""
    a, b = prev["amplitude"][i], cur["amplitude"][i]
    return abs(a - b) <= 1e-9 * max(a, b, 1e-300) or b == 0.0


def _record(m: dict, i: int) -> dict[str, np.ndarray]:
    rec = m["record"][i]
    ok = np.isfinite(rec[:, 0])
    rec = rec[ok]
    return {"t": rec[:, 0], "sigma": rec[:, 1], "u": rec[:, 2], "ubar": rec[:, 3]}


def simulate(loop: Loop, controller, disturbance: Disturbance | None = None, *, x0: float = DEFAULT_X0,
             dt: float | None = None, t_final: float | None = None, periods: int = 20,
             rtol: float | None = None, max_windows: int = 200, record_every: int = 0,
             state0=None, force: bool = False, progress=None) -> SimulationResult:
    """Steady-state chattering of one loop (a batch of one: the same kernel as everything else).

    Examples
    --------
    Paper 000's Table II loop (:math:`\\mu = 0.01`, :math:`k_1 = 2.127\\sqrt{10}`, :math:`k_2 = 11`); the
    paper's simulation column prints :math:`A = 5.653\\cdot10^{-3}`, :math:`\\omega = 70.299`,
    :math:`P = 8.009\\cdot10^{-2}` (its HB predicts 5.602e-3, 70.711, 7.846e-2). The first call compiles
    the kernel (minutes, once; cached on disk).

    >>> import math
    >>> from chatter_gym import Loop, SuperTwisting
    >>> r = simulate(Loop.second_order_actuator(mu=0.01), SuperTwisting(k1=2.127 * math.sqrt(10), k2=11.0))
    >>> print(f"A={r.amplitude:.3e} w={r.frequency:.2f} P={r.power:.3e} steady={r.steady}")
    A=5.652e-03 w=70.30 P=8.006e-02 steady=True

    Raises
    ------
    ValueError
        For an argument of the wrong type or out of range (named), or a run beyond the step
        budget (:class:`~chatter_gym.sim.budget.StepBudgetError`; ``force=True`` lifts the total)."""
    if not isinstance(loop, Loop):
        raise ValueError(f"loop must be a chatter_gym.Loop, got {type(loop).__name__} {loop!r}")
    if disturbance is not None and not isinstance(disturbance, Disturbance):
        raise ValueError(f"disturbance must be a chatter_gym.Disturbance or None, got {type(disturbance).__name__} "
                         f"{disturbance!r}")
    if isinstance(x0, (list, tuple, np.ndarray)) or isinstance(x0, (str, bytes)) or np.iscomplexobj(x0):
        raise ValueError(f"x0 must be one real number (the initial sigma; state0 sets a full state), got {x0!r}")
    return simulate_batch([loop], [controller], [disturbance or Disturbance()], [x0], dt=dt,
                          t_final=t_final, periods=periods, rtol=rtol, max_windows=max_windows,
                          record_every=record_every, state0=None if state0 is None else [state0], force=force,
                          progress=progress)[0]
