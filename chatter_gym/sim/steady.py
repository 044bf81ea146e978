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

Stop rule
---------
A window scales with the chattering period, the transient from a fixed :math:`\sigma_0` does not,
so the run may last :data:`SETTLE_FACTOR` times the loop's slowest time scale
(:func:`~chatter_gym.sim.stepsize.settling_time`), and at least :data:`MAX_WINDOWS` windows; an
explicit ``max_windows`` is a hard cap. A result that is not steady comes with an
:class:`UnsteadyWarning` saying why (``t_final`` too short, cap or budget reached, growth, divergence),
and a run that gives up with its amplitude still doubling is flagged ``growing``
(:data:`GROWTH_SAMPLES`). See docs/simulation.md, "Transient criterion and stop rule".
"""

from __future__ import annotations

import math
import warnings
from dataclasses import asdict, dataclass, field, replace
from typing import Any

import numpy as np

from ..params import Disturbance, Loop
from ..validation import check_int, real_array
from . import budget
from .batch import DEFAULT_STATE_BOUND, LoopBatch, _broadcast
from .budget import (EARLY_DIVERGENCE_STEPS, MAX_REFINEMENTS, StepBudgetError, UnresolvedStepWarning, check_budget,
                     early_divergence_dt, flag_unresolved, refined_dt)
from .divergence import scale_divergence_bounds
from .metrics import METRIC_KEYS
from .stepsize import STEPS_PER_TIME_CONSTANT, chattering_period_estimate, fastest_time_scale, settling_time

__all__ = ["SimulationResult", "simulate", "simulate_batch", "window_length", "DEFAULT_X0", "UnresolvedStepWarning",
           "UnsteadyWarning", "MAX_WINDOWS", "SETTLE_FACTOR", "GROWTH_SAMPLES", "STILL_RTOL"]

#: Default initial sigma (actuator at rest): any sigma0 != 0 starts the oscillation; 1 is outside
#: the chattering amplitude of every table case, so the run also shows the convergence to it.
DEFAULT_X0 = 1.0
#: Windows a convergence run measures at least before it gives up (``max_windows=None``).
MAX_WINDOWS = 200
#: ... and the run may last this many times the loop's slowest time scale
#: (:func:`~chatter_gym.sim.stepsize.settling_time`): the transient from a fixed sigma0 lasts
#: 0.5-5 of them on the paper's loops, whatever the actuator's mu, while a window scales with mu.
SETTLE_FACTOR = 20
#: An unsteady run whose amplitude, sampled at windows 1, 2, 4, 8, ..., rose at each of the last
#: this many samples (and doubled since the half-way window, to above sigma0 and its first
#: window's) is flagged ``growing``.
GROWTH_SAMPLES = 4
#: A loop that does not oscillate is at rest when its amplitude agrees over two windows to this, and
#: its rate would not move it by more than this over the slowest time scale (:func:`_stopped`).
STILL_RTOL = 1e-9


class UnsteadyWarning(UserWarning):
    """A result that is not a steady state (``steady=False``): the message says why (the transient
    outlasted the run, the amplitude grows, the loop diverged) and what would give one."""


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
    #: an unsteady run whose amplitude kept rising (doubling over its second half: GROWTH_SAMPLES)
    growing: bool = False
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
        # at least one whole period: a disturbance slower than the window (Omega = 1e-49) had 0 s
        w = max(1, math.ceil(w / Td - 1e-9)) * Td
    return w


def _result(m: dict, i: int, *, t_final, dt, window, steady, record=None, growing=False) -> SimulationResult:
    vals = {k: float(m[k][i]) for k in METRIC_KEYS}
    return SimulationResult(**vals, n_periods=int(m["n_periods"][i]), t_final=float(t_final), dt=float(dt),
                            window=float(window), steady=bool(steady), diverged=bool(m["diverged"][i]),
                            zeno_steps=int(m["zeno_steps"][i]), oscillating=bool(m["oscillating"][i]),
                            growing=bool(growing), trajectory=record)


def _agree(a: dict, b: dict, i: int, rtol: float) -> bool:
    for k in ("amplitude", "frequency", "power"):
        x, y = a[k][i], b[k][i]
        if not (abs(x - y) <= rtol * max(abs(x), abs(y), 1e-300)):
            return False
    return bool(a["oscillating"][i] and b["oscillating"][i])


def _check_args(dt, t_final, periods, rtol, max_windows, record_every):
    periods = check_int("periods", periods, 2)
    max_windows = None if max_windows is None else check_int("max_windows", max_windows, 1)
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
                   periods: int = 20, rtol: float | None = None, max_windows: int | None = None,
                   record_every: int = 0, state0=None, force: bool = False, progress=None) -> list[SimulationResult]:
    """Steady-state chattering of N loops in one batched run (see the module docstring).

    ``loops``, ``controllers``, ``disturbances`` and ``x0`` broadcast to a common length N. All N
    loops advance together in one kernel call per window; loops already steady are frozen.
    ``record_every`` > 0 returns the last window's trajectory sampled every that many steps.

    The run is estimated up front and refused beyond the step budget unless ``force``; after it,
    the step is checked against the measured chattering period and refined automatically where
    ``dt`` is automatic (``resolved = False`` and a warning where ``dt`` is fixed): see
    :mod:`chatter_gym.sim.budget`. ``progress(done, total)`` (seconds of simulated time, over all
    loops) is called between kernel calls. A result that is not steady (``steady=False``) comes
    with one :class:`UnsteadyWarning` (for the batch) that says why.
    """
    return _simulate_batch(loops, controllers, disturbances, x0, dt=dt, t_final=t_final, periods=periods,
                           rtol=rtol, max_windows=max_windows, record_every=record_every, state0=state0,
                           force=force, progress=progress, stacklevel=4)


def _simulate_batch(loops, controllers, disturbances, x0, *, dt, t_final, periods, rtol, max_windows,
                    record_every, state0, force, progress, stacklevel) -> list[SimulationResult]:
    periods, max_windows, record_every = _check_args(dt, t_final, periods, rtol, max_windows, record_every)
    batch = LoopBatch(loops, controllers, disturbances, x0, dt=dt, state0=state0)
    ctrls = _broadcast(controllers, batch.N, "controllers")
    sigma0 = batch.sigma.copy()

    def early(r, i):  # the step that resolves a divergence in the first steps (module budget), or None
        return early_divergence_dt(r, batch.loops[i], ctrls[i], batch.disturbances[i], float(sigma0[i]))

    res, why = _run(batch, t_final, periods, rtol, max_windows, record_every, force, progress, ctrls)
    if dt is not None:
        _warn_unsteady(why, stacklevel)
        out = []
        for i, r in enumerate(res):
            h = early(r, i)
            if h is not None:
                warnings.warn(f"dt = {r.dt:.3g} s does not resolve this run: it diverged at t = {r.t_final:.3g} s, "
                              f"within {EARLY_DIVERGENCE_STEPS} steps, and the controller moves sigma on a time "
                              f"scale of {h * STEPS_PER_TIME_CONSTANT:.3g} s from sigma0 = {sigma0[i]:.3g}: the "
                              f"divergence may be the step's; flagged resolved=False; dt = {h:.3g} s would resolve "
                              "it (or leave dt automatic)", UnresolvedStepWarning, stacklevel=stacklevel - 1)
            r = flag_unresolved(r, batch.loops[i], warn=h is None)
            out.append(replace(r, resolved=False) if h is not None else r)
        return out
    for _ in range(MAX_REFINEMENTS):
        new_dt = {}
        for i, r in enumerate(res):
            hs = [h for h in (refined_dt(r, batch.loops[i]), early(r, i)) if h is not None]
            if hs:
                new_dt[i] = min(hs)
        if not new_dt:
            break
        redo = sorted(new_dt)
        x0s = np.broadcast_to(np.asarray(x0, dtype=float), (batch.N,))
        sub = LoopBatch([batch.loops[i] for i in redo], [ctrls[i] for i in redo],
                        [batch.disturbances[i] for i in redo], x0s[redo], dt=[new_dt[i] for i in redo],
                        state0=None if state0 is None else [state0[i] for i in redo])
        tf = None if t_final is None else np.broadcast_to(t_final, (batch.N,))[redo]
        try:
            redone = _run(sub, tf, periods, rtol, max_windows, record_every, force, progress,
                          [ctrls[i] for i in redo])
        except StepBudgetError as e:
            first = [(i, res[i]) for i in redo if early(res[i], i) is not None]
            if not first:
                raise
            i, r = first[0]
            raise StepBudgetError(
                f"{'' if batch.N == 1 else f'loop {i}: '}the automatic step dt = {r.dt:.3g} s diverged at t = "
                f"{r.t_final:.3g} s, within {EARLY_DIVERGENCE_STEPS} steps, because it does not resolve the "
                f"controller's time scale ({new_dt[i] * STEPS_PER_TIME_CONSTANT:.3g} s from sigma0 = "
                f"{sigma0[i]:.3g}; the loop's own is {fastest_time_scale(batch.loops[i]):.3g} s); at the step "
                f"that does, dt = {new_dt[i]:.3g} s, the run cannot be held: its time scales are too far apart "
                f"({e.reason})") from None
        for i, r, w in zip(redo, *redone):
            res[i], why[i] = r, w
    _warn_unsteady(why, stacklevel)
    return [flag_unresolved(r, batch.loops[i], warn=False) for i, r in enumerate(res)]


def _warn_unsteady(why: list, stacklevel: int) -> None:
    """One :class:`UnsteadyWarning` for the results that are not steady (all of one, the first
    three of a batch with their indices)."""
    bad = [(i, w) for i, w in enumerate(why) if w is not None]
    if not bad:
        return
    if len(why) == 1:
        msg = f"not a steady result: {bad[0][1]}"
    else:
        shown = "; ".join(f"[{i}] {w}" for i, w in bad[:3])
        msg = f"{len(bad)} of {len(why)} results are not steady (steady=False): {shown}" + (
            f"; and {len(bad) - 3} more" if len(bad) > 3 else "")
    warnings.warn(msg, UnsteadyWarning, stacklevel=stacklevel)


def _advance_chunked(batch: LoopBatch, duration: np.ndarray, progress, clock) -> None:
    """Advance unmeasured time in kernel calls of at most ``MAX_STEPS_PER_CALL`` steps each."""
    left = np.asarray(duration, dtype=float).copy()
    chunk = budget.MAX_STEPS_PER_CALL * batch.dt
    while np.any(left > 0):
        step = np.minimum(left, chunk)
        batch.advance(step, measure_from=np.inf)
        left = np.where(batch.diverged, 0.0, left - step)
        clock(float(step.sum()))


def _run(batch, t_final, periods, rtol, max_windows, record_every, force, progress, ctrls):
    """Run ``batch`` (fixed ``t_final`` or until steady); returns (results, reasons), a reason (str)
    for each result that is not steady (see :func:`_reason`) and None for the others."""
    N = batch.N
    W = np.array([window_length(lp, d, periods) for lp, d in zip(batch.loops, batch.disturbances)])
    has_dist = np.array([d.alpha > 0 for d in batch.disturbances])
    tol = np.where(has_dist, 1e-3, 1e-7) if rtol is None else np.full(N, float(rtol))
    sigma0 = batch.sigma
    slow = np.array([settling_time(lp, c, d, s0 if s0 != 0 else 1.0)
                     for lp, c, d, s0 in zip(batch.loops, ctrls, batch.disturbances, sigma0)])
    scale_divergence_bounds(batch, ctrls, slow)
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

    ctx = {"W": W, "tol": tol, "slow": slow, "sigma0": sigma0, "record_every": record_every}
    if t_final is not None:
        return _run_fixed(batch, tf, ctx, progress, clock)
    if max_windows is None:  # the slowest time scale, not only the chattering period (which scales with mu)
        with np.errstate(over="ignore"):
            cap = np.maximum(MAX_WINDOWS, np.ceil(SETTLE_FACTOR * slow / W))
    else:
        cap = np.full(N, float(max_windows))
    ctx["cap"], ctx["explicit_cap"] = cap, max_windows is not None
    return _run_converge(batch, ctx, force, clock)


def _run_fixed(batch, tf, ctx, progress, clock):
    """Exactly [0, t_final]: lead-in, then the last two windows; steady if they agree."""
    N, W, rec = batch.N, ctx["W"], ctx["record_every"]
    lead = tf - 2 * W
    if np.any(lead > 0):
        _advance_chunked(batch, np.maximum(lead, 0.0), progress, clock)
    prev = batch.advance(W)
    clock(float(W.sum()))
    last = batch.advance(W, record_every=rec)
    clock(float(W.sum()))
    res, why = [], []
    for i in range(N):
        steady = (_agree(prev, last, i, ctx["tol"][i]) or _stopped(prev, last, i, ctx["slow"][i])) and not batch.diverged[i]
        res.append(_result(last, i, t_final=batch.t[i], dt=batch.dt[i], window=W[i], steady=steady,
                           record=_record(last, i) if rec else None))
        why.append(None if steady else _reason(res[-1], ctx, i, "diverged" if batch.diverged[i] else "t_final"))
    return res, why


def _run_converge(batch, ctx, force, clock):
    """Warm-up, then windows until two agree, the loop stops still, diverges, or reaches its cap
    (``ctx["cap"]`` windows) or the step budget; the amplitude of the last windows says ``growing``."""
    N, W, rec, cap = batch.N, ctx["W"], ctx["record_every"], ctx["cap"]
    batch.advance(W, measure_from=np.inf)  # warm-up
    prev = batch.advance(W)
    clock(float(2 * W.sum()))
    first = prev["amplitude"].copy()
    samples: list[list[float]] = [[float(a)] for a in first]  # the amplitude at windows 1, 2, 4, 8, ...
    done = np.zeros(N, dtype=bool)
    final: list[SimulationResult | None] = [None] * N
    why: list[str | None] = [None] * N
    spent = 2 * W / batch.dt  # steps so far (warm-up, first window)
    count = np.zeros(N, dtype=np.int64)  # windows taken, per loop

    def give_up(i: int, kind: str) -> None:
        grew = _grew(samples[i], float(prev["amplitude"][i]), max(abs(ctx["sigma0"][i]), first[i]))
        r = _result(prev, i, t_final=batch.t[i], dt=batch.dt[i], window=W[i], steady=False,
                    record=_record(prev, i) if rec and "record" in prev else None, growing=grew)
        final[i], why[i] = r, _reason(r, ctx, i, "growing" if grew else kind)
        done[i] = True

    while True:
        active = ~done & ~batch.diverged
        for i in np.flatnonzero(active & (count >= cap)):
            give_up(i, "cap")
        for i in np.flatnonzero(active & ~done & (not force) & (spent + W / batch.dt > budget.MAX_STEPS)):
            give_up(i, "budget")  # the result so far, flagged (module budget)
        active &= ~done
        if not active.any():
            break
        spent = np.where(active, spent + W / batch.dt, spent)
        count += active
        cur = batch.advance(np.where(active, W, 0.0), record_every=rec)
        clock(float(W[active].sum()))
        for i in np.flatnonzero(active & ((count & (count - 1)) == 0)):  # windows 1, 2, 4, 8, ...
            samples[i].append(float(cur["amplitude"][i]))
        for i in np.flatnonzero(active):
            ok = _agree(prev, cur, i, ctx["tol"][i])
            stopped = _stopped(prev, cur, i, ctx["slow"][i])
            if ok or batch.diverged[i] or stopped:
                done[i] = True
                steady = (ok or stopped) and not batch.diverged[i]
                final[i] = _result(cur, i, t_final=batch.t[i], dt=batch.dt[i], window=W[i], steady=steady,
                                   record=_record(cur, i) if rec else None)
                why[i] = None if steady else _reason(final[i], ctx, i, "diverged")
        prev = {k: np.where(active, cur[k], prev[k]) if k != "record" else cur[k] for k in cur}
    for i in range(N):
        if final[i] is None:  # diverged in the warm-up or the first window
            final[i] = _result(prev, i, t_final=batch.t[i], dt=batch.dt[i], window=W[i], steady=False,
                               record=_record(prev, i) if rec and "record" in prev else None)
            why[i] = _reason(final[i], ctx, i, "diverged")
    return final, why


def _grew(samples: list[float], last: float, start: float) -> bool:
    """Growth over the run: the amplitude sampled at windows 1, 2, 4, ... rose at each of the last
    ``GROWTH_SAMPLES`` samples and the last window, is at least twice the sample from before the
    half-way window, and is above where the run started. (Per window the amplitude wanders by 10 %
    on the STA on 1/s^2 while it grows by 1 %, so the test looks at doubling times, not neighbours.)"""
    seq = samples[-GROWTH_SAMPLES:] + [last]
    return bool(len(samples) >= GROWTH_SAMPLES and all(b > a for a, b in zip(seq, seq[1:]))
                and last > 2 * samples[-1 if len(samples) == 1 else -2] and last > start)


def _stopped(prev: dict, cur: dict, i: int, slow: float) -> bool:
    """Two windows without oscillation and with the same amplitude, and a rate of sigma that would
    not move it by more than that over the loop's slowest time scale ``slow`` either (Zeno steps,
    a sliding mode, excepted): converged to rest (steady). Without the rate a window far shorter
    than the transient looked still (mu = 1e-30: 1e-28 s windows of sigma drifting from 1 at 1.5/s)."""
    if cur["oscillating"][i] or prev["oscillating"][i] or not _still(prev, cur, i):
        return False
    a = cur["amplitude"][i]
    drift = math.sqrt(max(float(cur["power_window"][i]), 0.0)) * slow
    return bool(cur["zeno_steps"][i] > 0 or a == 0.0 or drift <= STILL_RTOL * a)


def _reason(r: SimulationResult, ctx: dict, i: int, kind: str) -> str:
    """Why ``r`` is not a steady result, and what would give one (the text of :class:`UnsteadyWarning`)."""
    W, tol, slow, s0 = ctx["W"][i], ctx["tol"][i], ctx["slow"][i], ctx["sigma0"][i]
    scale = (f"the loop's slowest time scale from sigma0 = {s0:.3g} (reach, poles, disturbance) is "
             f"{slow:.3g} s")
    zeno = (f"; the last window has {r.zeno_steps} Zeno steps: a sliding mode, whose switching the step "
            "sets" if r.zeno_steps else "")
    if kind == "diverged":
        return (f"the run diverged at t = {r.t_final:.3g} s (a state component beyond {DEFAULT_STATE_BOUND:.0e} "
                "times its own scale: initial state or response to the control): there is no chattering to measure")
    if kind == "growing":
        return (f"the amplitude kept growing over the run's windows of {W:.3g} s (more than doubled over its "
                f"second half), to {r.amplitude:.3g} at t = {r.t_final:.3g} s (sigma0 = {s0:.3g}): the loop is "
                "unstable under this controller, or still far from its orbit; flagged growing")
    if kind == "t_final":
        return (f"the last two windows of [0, {r.t_final:.3g}] s do not agree to rtol = {tol:g}: the result may "
                f"be a transient ({scale}){zeno}; give a longer t_final, or none (run until steady)")
    if kind == "budget":
        return (f"the run spent the step budget ({budget.MAX_STEPS:.0e} steps of dt = {r.dt:.3g} s, t = "
                f"{r.t_final:.3g} s) before two windows agreed to rtol = {tol:g} ({scale}){zeno}: the result "
                "may be a transient; pass force=True (--force), start closer to the orbit (x0), or give t_final")
    cap = ctx["cap"][i]
    limit = (f"max_windows = {cap:.0f}" if ctx["explicit_cap"] else
             f"the cap of {cap:.0f} windows (at least {MAX_WINDOWS}, and {SETTLE_FACTOR} times {scale})")
    return (f"two consecutive windows of {W:.3g} s did not agree to rtol = {tol:g} within {limit}, t = "
            f"{r.t_final:.3g} s{zeno}: the result is the last window's; raise max_windows, start closer to the "
            "orbit (x0), or give t_final")


def _still(prev: dict, cur: dict, i: int) -> bool:
    """A loop that has stopped oscillating and whose amplitude no longer changes has converged
    (to an equilibrium or an ideal sliding mode)."""
    a, b = prev["amplitude"][i], cur["amplitude"][i]
    return abs(a - b) <= STILL_RTOL * max(a, b, 1e-300) or b == 0.0


def _record(m: dict, i: int) -> dict[str, np.ndarray]:
    rec = m["record"][i]
    ok = np.isfinite(rec[:, 0])
    rec = rec[ok]
    return {"t": rec[:, 0], "sigma": rec[:, 1], "u": rec[:, 2], "ubar": rec[:, 3]}


def simulate(loop: Loop, controller, disturbance: Disturbance | None = None, *, x0: float = DEFAULT_X0,
             dt: float | None = None, t_final: float | None = None, periods: int = 20,
             rtol: float | None = None, max_windows: int | None = None, record_every: int = 0,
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
    if state0 is not None:
        state0 = real_array("state0", state0)  # named here: the batch would call it state0[0]
    return _simulate_batch([loop], [controller], [disturbance or Disturbance()], [x0], dt=dt,
                           t_final=t_final, periods=periods, rtol=rtol, max_windows=max_windows,
                           record_every=record_every, state0=None if state0 is None else [state0], force=force,
                           progress=progress, stacklevel=4)[0]
