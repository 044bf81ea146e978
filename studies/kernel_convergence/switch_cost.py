"""What a switch costs: ns per kernel step of one STA loop at 32 ... 8192 steps per period.

The paper-000 loop (mu = 0.01) under STA at the HB amplitude-optimal gains, F = sin(10 t), 2000
chattering periods after 20 of settling, best of 3. At 8192 steps per period switches are rare and
the figure is a plain step's; the excess at fewer steps is the switches' (two per period).

Run from the repository root: ``python -m studies.kernel_convergence.switch_cost``.
"""

from __future__ import annotations

import math
import time

from chatter_gym import Disturbance, Loop, SuperTwisting
from chatter_gym.hb import design_sta
from chatter_gym.sim import LoopBatch

MU, OMEGA, ALPHA = 0.01, 10.0, 1.0
PERIODS, SETTLE, REPEATS = 2000, 20, 3


def ns_per_step(steps_per_period: int) -> float:
    design = design_sta(ALPHA * OMEGA, mu=MU, objective="amplitude")
    period = 2 * math.pi / design.frequency
    best = math.inf
    for _ in range(REPEATS):
        batch = LoopBatch(Loop.second_order_actuator(MU), SuperTwisting(design.k1, design.k2),
                          Disturbance(ALPHA, OMEGA), dt=period / steps_per_period)
        batch.advance(SETTLE * period)
        t0 = time.perf_counter()
        batch.advance(PERIODS * period, measure_from=float(batch.t[0]))
        best = min(best, time.perf_counter() - t0)
    return 1e9 * best / (PERIODS * steps_per_period)


def main() -> None:
    plain = ns_per_step(8192)
    for spp in (32, 64, 128, 1024):
        ns = ns_per_step(spp)
        print(f"{spp:5d} steps per period: {ns:6.1f} ns per step, {(ns - plain) * spp / 2 / 1e3:.2f} us per switch "
              f"beyond a plain step of {plain:.1f} ns")


if __name__ == "__main__":
    main()
