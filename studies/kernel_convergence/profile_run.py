"""A run to profile the kernel on: the paper-000 loop (mu = 0.01) under STA at the HB
amplitude-optimal gains, F = sin(10 t), 32 steps per chattering period, 20 periods of settling (the
constants of :mod:`switch_cost`),
then ``--periods`` more in one ``LoopBatch.advance`` (the first harmonic on with ``--harmonic``);
prints the time per period. Under a sampling profiler the settling and the import are a fixed
cost, so give it many periods:

    perf record -e cpu-clock -F 2000 python -m studies.kernel_convergence.profile_run --periods 600000
    perf report --no-children --sort dso,symbol

(numba's code shows as ``[JIT]``, libm's calls by name: how "Landed (1fff2bb)" in this folder's
README found the sines.)
"""

from __future__ import annotations

import argparse
import math
import time

from chatter_gym import Disturbance, Loop, SuperTwisting
from chatter_gym.hb import design_sta
from chatter_gym.sim import LoopBatch

from .switch_cost import ALPHA, MU, OMEGA, SETTLE


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--periods", type=int, default=100000)
    ap.add_argument("--harmonic", action="store_true", help="accumulate the first harmonic")
    args = ap.parse_args(argv)
    if args.periods < 1:
        ap.error("--periods must be >= 1")
    d = design_sta(ALPHA * OMEGA, mu=MU, objective="amplitude")
    period = 2 * math.pi / d.frequency
    b = LoopBatch(Loop.second_order_actuator(MU), SuperTwisting(d.k1, d.k2), Disturbance(ALPHA, OMEGA),
                  dt=period / 32)
    b.advance(SETTLE * period)
    t0 = time.perf_counter()
    b.advance(args.periods * period, measure_from=float(b.t[0]), first_harmonic=args.harmonic)
    print(f"{(time.perf_counter() - t0) / args.periods * 1e6:.3f} us per chattering period")


if __name__ == "__main__":
    main()
