"""The orbit benchmark along one parameter path into a fold: the ratio against the largest multiplier.

The loop is the fold case of :mod:`bench_orbit` (and of studies/orbits/README.md, ``tests/orbits/orbit_systems.py``):
W = 1/(s^4 + 2.4 s^3 + 2.8 s^2 + 2.4 s + 1) under the relay (M = 1) with hysteresis b. The stable
symmetric orbit meets the unstable one in a fold at b* = 1.4448164537 (studies/orbits/README.md, Validation), and
its largest Floquet multiplier goes from 0.46 at b = 1.40 to 1 there (1 - lambda ~ 5.8 sqrt(b* - b)
close to it). Each row is timed exactly as :func:`bench_orbit.bench_case` times the cases of
:mod:`bench_orbit` (orbit at rtol 1e-6 against the cheapest simulation within 1e-6 of a rtol-1e-10
reference orbit, best of N, CPU-time and kernel-step ratios). ``need`` is ln(1e-6)/ln(lambda): the
periods over which a transient of size 1 decays to 1e-6.

The crossover printed at the end is the largest multiplier where the CPU ratio reaches 10x, by linear
interpolation in ln(1 - lambda) between the two rows around it.
Run: ``python benchmarks/bench_orbit_branch.py [--repeat N] [--cases] [--pool]`` (``--cases``: bench_orbit's
own rows first, in the same run; ``--pool``: as in bench_orbit, one thread by default).
"""

from __future__ import annotations

import math

import bench_orbit
from bench_orbit import CASES, FOLD_LOOP, FOOTER, HEADER, bench_case

from chatter_gym.params import FirstOrderSMC

#: The fold of the relay orbits of FOLD_LOOP in the hysteresis b (studies/orbits/README.md: dense scan of the
#: closed-form condition; continuation agrees to 1.1e-9).
B_FOLD = 1.4448164537
#: Distances b* - b of the path: largest multipliers ~0.46, 0.71, 0.80, 0.90, 0.95, 0.976 (bench_orbit's
#: fold case, b = 1.4448), 0.99, 0.995.
DISTANCES = (4.48164537e-2, 4.8164537e-3, 1.2e-3, 3.0e-4, 7.5e-5, 1.64537e-5, 3.0e-6, 7.5e-7)
X0 = 3.0
GOAL = 10.0


def path():
    """(label, loop, controller, x0) along the path, farthest from the fold first."""
    for d in DISTANCES:
        b = round(B_FOLD - d, 10)
        yield f"FOSMC fold loop, b = {b:.10f} (b* - b = {d:.2g})", FOLD_LOOP, FirstOrderSMC(1.0, hysteresis=b), X0


def crossover(rows, goal=GOAL):
    """``(lambda, periods the simulation needed)`` where the CPU ratio first reaches ``goal``, linear in
    ln(1 - lambda) between the rows around it (None if it never does, or from the first row on)."""
    for a, b in zip(rows, rows[1:]):
        if a["cpu"] < goal <= b["cpu"]:
            f = (math.log(goal) - math.log(a["cpu"])) / (math.log(b["cpu"]) - math.log(a["cpu"]))
            lam = 1 - math.exp((1 - f) * math.log(1 - a["lam"]) + f * math.log(1 - b["lam"]))
            return lam, math.exp((1 - f) * math.log(a["periods"]) + f * math.log(b["periods"]))
    return None


def main(with_cases: bool) -> None:
    print(HEADER + f" | {'need':>5s}")
    if with_cases:
        for case in CASES:
            print(bench_case(*case)["line"], flush=True)
        print("-- path into the fold of the FOSMC fold loop (hysteresis b -> b*):")
    rows = []
    for case in path():
        row = bench_case(*case)
        rows.append(row)
        print(f"{row['line']} | {math.log(1e-6) / math.log(row['lam']):5.0f}", flush=True)
    print(FOOTER + " need: ln(1e-6)/ln(lam) periods.")
    timed = [r for r in rows if math.isfinite(r["cpu"])]
    cross = crossover(timed)
    if cross is not None:
        verdict = f"from lam ~ {cross[0]:.3f} on (simulation ~ {cross[1]:.0f} periods)"
    elif timed and min(r["cpu"] for r in timed) >= GOAL:
        least = min(timed, key=lambda r: r["cpu"])
        verdict = f"on every row (least {least['cpu']:.1f}x, at lam = {least['lam']:.3f})"
    else:
        verdict = "never on this path"
    print("CPU ratio >= 10x: " + verdict)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=bench_orbit.REPEAT, help="best of this many runs")
    ap.add_argument("--cases", action="store_true", help="bench_orbit's own rows first, in the same run")
    ap.add_argument("--pool", action="store_true", help="let the kernel dispatcher use the thread pool")
    args = ap.parse_args()
    bench_orbit.REPEAT = max(1, args.repeat)
    bench_orbit.one_thread(not args.pool)
    main(args.cases)
