"""Sweep scale-out (not a test): wall time of one sweep on 1 and 2 workers, Ray's per-task overhead
beside a real task's cost, and from these a measured extrapolation of the speed-up on N workers.

    python benchmarks/bench_sweep.py [--tasks 48] [--trivial 400] [--workers-max 64]

Measured in one run, side by side (each wall time the best of 2 runs): the same sweep
(disturbed paper-000 STA points, the showcase's costliest kind) into fresh directories with the
local backend (1 process in-line, 2 processes) and with a private local Ray of 1 and of 2 CPUs.
Workers are warmed up first (imports, numba cache load) so that the times compare task
execution; Ray's start-up is reported on its own line.

Extrapolation (a model fitted to the measurements above, not a measurement on N machines): with
mean task cost ``c`` and per-task overhead ``o`` (the wall time per trivial task through
``ray.wait`` with 2 workers: submission, scheduling, result transfer, all serial in the driver),
``T(N) = n c / N + n o`` for ``n`` tasks, so the speed-up is ``S(N) = N c / (c + N o)``, at most
``c / o``. The model is checked against the measured 2-worker time.
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from pathlib import Path

import numpy as np

from chatter_gym.execution import LocalExecutor, RayExecutor
from chatter_gym.sweep import parse_spec, run_sweep


def spec(n_tasks: int):
    n_mu = max(1, n_tasks // 4)
    return parse_spec({"name": "bench", "compute": ["simulate", "hb"], "studies": [
        {"name": "disturbed", "fixed": {"mu": 0.01, "controller": "sta", "c2": 1.1, "disturbed": True, "windows": 10},
         "grid": {"c1": [1.5, 2.0, 2.5, 3.0], "mu_Omega": {"logspace": [-2.5, 0.5, n_mu]}}}]})


def trivial(i: int) -> int:
    return i


def time_sweep(sp, executor, repeat: int = 2) -> tuple[float, list[float]]:
    """Best of ``repeat`` runs into fresh directories (the machine is shared) and the task costs."""
    best, costs = float("inf"), []
    for _ in range(repeat):
        with tempfile.TemporaryDirectory() as d:
            t0 = time.perf_counter()
            run_sweep(sp, d, executor=executor, table_every=1e9)
            wall = time.perf_counter() - t0
            if wall < best:
                best = wall
                costs = [json.loads(x)["seconds"] for x in (Path(d) / "results.jsonl").read_text().splitlines()]
    return best, costs


def ray_run(sp, cpus: int, n_trivial: int) -> dict:
    import ray

    t0 = time.perf_counter()
    ray.init(address="local", num_cpus=cpus, include_dashboard=False, log_to_driver=False,
             object_store_memory=256 * 1024 ** 2)
    start = time.perf_counter() - t0
    try:
        with RayExecutor() as ex:
            ex.map(time_sweep_warm, [(k,) for k in range(cpus * 2)])  # every worker imports and loads numba
            wall, costs = time_sweep(sp, ex)
            t0 = time.perf_counter()
            ex.map(trivial, [(i,) for i in range(n_trivial)])
            overhead = (time.perf_counter() - t0) / n_trivial
    finally:
        ray.shutdown()
    return {"start": start, "wall": wall, "costs": costs, "overhead": overhead}


def time_sweep_warm(k: int) -> int:
    from chatter_gym.sweep import compute_point

    compute_point({"mu": 0.01, "controller": "sta", "disturbed": True, "mu_Omega": 0.3, "windows": 1}, ("simulate", "hb"))
    return k


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--tasks", type=int, default=48)
    ap.add_argument("--trivial", type=int, default=400)
    ap.add_argument("--workers-max", type=int, default=64)
    a = ap.parse_args()
    sp = spec(a.tasks)
    n = len(sp.tasks)
    time_sweep_warm(0)  # numba cache in this process too
    local1, _ = time_sweep(sp, LocalExecutor(1))
    with LocalExecutor(2) as ex:
        ex.map(time_sweep_warm, [(0,), (1,)])
        local2, _ = time_sweep(sp, ex)
    r1 = ray_run(sp, 1, a.trivial)
    r2 = ray_run(sp, 2, a.trivial)
    costs = r1["costs"]  # measured inside the tasks of the 1-CPU Ray run
    c = float(np.mean(costs))
    o = r2["overhead"]
    print(f"sweep of {n} tasks (disturbed paper-000 STA points); mean task cost c = {c * 1e3:.1f} ms "
          f"(min {min(costs) * 1e3:.1f}, max {max(costs) * 1e3:.1f})")
    print(f"{'backend':28s} {'wall [s]':>9s} {'speed-up vs 1':>14s}")
    print(f"{'local, 1 (in-line)':28s} {local1:9.2f} {1.0:14.2f}")
    print(f"{'local, 2 processes':28s} {local2:9.2f} {local1 / local2:14.2f}")
    print(f"{'ray, 1 CPU':28s} {r1['wall']:9.2f} {r1['wall'] / r1['wall']:14.2f}")
    print(f"{'ray, 2 CPUs':28s} {r2['wall']:9.2f} {r1['wall'] / r2['wall']:14.2f}")
    print(f"ray start-up (ray.init, local): {r1['start']:.1f} s and {r2['start']:.1f} s (not in the walls above)")
    print(f"ray overhead per trivial task: {r1['overhead'] * 1e3:.2f} ms (1 CPU), {o * 1e3:.2f} ms (2 CPUs); "
          f"a real task costs c = {c * 1e3:.1f} ms, i.e. overhead/c = {o / c:.1%}")
    pred2 = n * c / 2 + n * o
    print(f"model T(N) = n c / N + n o: predicts {pred2:.2f} s for 2 workers, measured {r2['wall']:.2f} s "
          "(the machine is shared: other users' load shows up here)")
    print("EXTRAPOLATION (model from the numbers above, not measured on N workers): S(N) = N c / (c + N o)")
    for N in (1, 2, 4, 8, 16, 32, a.workers_max):
        print(f"  N = {N:4d}: S = {N * c / (c + N * o):6.1f}")
    print(f"  limit c / o = {c / o:.0f} (the driver submits and collects every task); larger tasks "
          "(the oracle, ~3 s each) push the limit up proportionally")


if __name__ == "__main__":
    main()
