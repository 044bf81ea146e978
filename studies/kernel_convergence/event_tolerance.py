r"""What the env's event tolerance costs in accuracy and saves in time.

The env locates a switch to ``EVENT_RTOL`` (:mod:`chatter_gym.envs.core`, 1e-9) of its sub-step,
the library to 1e-13 (``LoopBatch.advance(event_rtol=...)``). For each case of
:mod:`.convergence`'s table (the paper-000 loop under each controller family, without and with
sin(10 t)) at 16, 32 and 64 steps per period, three relative errors of amplitude, frequency and
averaged power: RK4's own (the run at 1e-13 against the run at 8192 steps per period), the
tolerance's (the run at EVENT_RTOL against the run at 1e-13, the same step), and the run at EVENT_RTOL
against the reference. Then the choice: at 32 steps per period, undisturbed, the largest of the
three relative moves against 1e-13 for each of :data:`SCAN`, beside RK4's own error; and the time
per chattering period of switch_cost's STA loop (HB amplitude-optimal gains, F = sin(10 t)) and of
the ideal relay (M = 1.2) at 32 steps per period with the first harmonic off (the env's setting), at
1e-13 and at each of :data:`SCAN`, interleaved in one process, best of ``--repeats``.

Run from the repository root: ``python -m studies.kernel_convergence.event_tolerance``.
"""

from __future__ import annotations

import argparse
import functools
import math
import time

from chatter_gym import Disturbance, FirstOrderSMC, Loop, SuperTwisting
from chatter_gym.envs.core import EVENT_RTOL
from chatter_gym.hb import design_sta
from chatter_gym.sim import LoopBatch
from chatter_gym.sim._kernel.layout import NEWTON_RTOL

from .convergence import CONTROLLERS, QUANTITIES, REFERENCE_STEPS, run_case
from .switch_cost import ALPHA, MU, OMEGA, SETTLE

#: the library's default, the event to rounding
STRICT = NEWTON_RTOL
STEPS = (16, 32, 64)
TIMED_PERIODS = 400
#: the tolerances the choice was made among
SCAN = (1e-7, 1e-8, 1e-9, 1e-10, 1e-11)

#: each run once: the accuracy table and the scan share their references and strict runs (the
#: controllers are frozen dataclasses, so the arguments hash)
_run = functools.lru_cache(maxsize=None)(run_case)


def _rel(a: float, b: float) -> float:
    return abs(a - b) / abs(b)


def accuracy_rows() -> list[str]:
    lines = ["| case | steps per period | quantity | RK4's error (1e-13) | the tolerance's (EVENT_RTOL vs 1e-13) "
             "| EVENT_RTOL's error |", "|---|---|---|---|---|---|"]
    for name, ctrl in CONTROLLERS.items():
        for alpha in (0.0, 1.0):
            ref = _run(ctrl, alpha, REFERENCE_STEPS, STRICT)
            for spp in STEPS:
                strict, loose = _run(ctrl, alpha, spp, STRICT), _run(ctrl, alpha, spp, EVENT_RTOL)
                for i, q in QUANTITIES:
                    lines.append(f"| {name}, alpha = {alpha:g} | {spp} | {q} | {_rel(strict[i], ref[i]):.1e} | "
                                 f"{_rel(loose[i], strict[i]):.1e} | {_rel(loose[i], ref[i]):.1e} |")
    return lines


def scan_rows() -> list[str]:
    lines = ["| case (32 steps per period, F = 0) | RK4's error | " + " | ".join(f"{t:g}" for t in SCAN) + " |",
             "|---|---|" + "---|" * len(SCAN)]
    for name, ctrl in CONTROLLERS.items():
        ref, strict = _run(ctrl, 0.0, REFERENCE_STEPS, STRICT), _run(ctrl, 0.0, 32, STRICT)

        def worst(a, b):
            return max(_rel(a[i], b[i]) for i, _ in QUANTITIES)

        moves = [worst(_run(ctrl, 0.0, 32, t), strict) for t in SCAN]
        lines.append(f"| {name} | {worst(strict, ref):.1e} | " + " | ".join(f"{m:.1e}" for m in moves) + " |")
    return lines


def _period_time(ctrl, period: float, event_rtol: float) -> float:
    b = LoopBatch(Loop.second_order_actuator(MU), ctrl, Disturbance(ALPHA, OMEGA), dt=period / 32)
    b.advance(SETTLE * period, event_rtol=event_rtol, first_harmonic=False)
    t0 = time.perf_counter()
    b.advance(TIMED_PERIODS * period, measure_from=float(b.t[0]), event_rtol=event_rtol, first_harmonic=False)
    return (time.perf_counter() - t0) / TIMED_PERIODS


def timing_rows(repeats: int) -> list[str]:
    d = design_sta(ALPHA * OMEGA, mu=MU, objective="amplitude")
    cases = {"STA (HB amplitude-optimal)": (SuperTwisting(d.k1, d.k2), 2 * math.pi / d.frequency),
             "ideal relay (M = 1.2)": (FirstOrderSMC(1.2), 2 * math.pi * MU)}
    tols = (STRICT, *SCAN)
    lines = ["| loop (32 steps per period, F = sin(10 t)), us per period | " + " | ".join(f"{t:g}" for t in tols) + " |",
             "|---|" + "---|" * len(tols)]
    for name, (ctrl, period) in cases.items():
        best = dict.fromkeys(tols, math.inf)
        for r in range(repeats):  # interleaved, the order alternating
            for tol in (tols if r % 2 == 0 else tols[::-1]):
                best[tol] = min(best[tol], _period_time(ctrl, period, tol))
        lines.append(f"| {name} | " + " | ".join(f"{best[t] * 1e6:.2f} ({best[t] / best[STRICT]:.2f})" for t in tols)
                     + " |")
    return lines


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--no-accuracy", action="store_true", help="the timings alone")
    args = ap.parse_args(argv)
    if args.repeats < 1:
        ap.error("--repeats must be >= 1")
    print(f"EVENT_RTOL = {EVENT_RTOL:g}")
    if not args.no_accuracy:
        print("\n".join(accuracy_rows()))
        print()
        print("\n".join(scan_rows()))
        print()
    print("\n".join(timing_rows(args.repeats)))


if __name__ == "__main__":
    main()
