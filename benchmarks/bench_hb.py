"""Benchmark of the harmonic-balance solver.

1. Median time of one general-W(s) super-twisting solve (002 Table I loop, 5th order; target < 1 ms).
2. Side by side with python-control's ``describing_function_response`` on the relay loop
   1/(s (mu s + 1)^2) at mu = 1, 0.1, 0.01, 0.001 (time, and whether it finds the cycle w = 1/mu).
   Skipped with a message if ``import control`` fails (python-control is not a project dependency).

Run: ``python benchmarks/bench_hb.py``.
"""

from __future__ import annotations

import statistics
import time
import warnings

import numpy as np

from chatter_gym.hb import harmonic_balance
from chatter_gym.params import FirstOrderSMC, Loop, SuperTwisting, TransferFunction


def _median_time(fn, repeat: int = 200) -> float:
    fn()  # warm-up
    ts = []
    for _ in range(repeat):
        t = time.perf_counter()
        fn()
        ts.append(time.perf_counter() - t)
    return statistics.median(ts)


def bench_sta() -> None:
    W = TransferFunction((1.0, 1.0), tuple(np.polymul([1e-4, 0.01, 1.0], [1.0, 1.0, 1.0])))
    ctrl = SuperTwisting(0.6, 0.8)
    for scan in (True, False):
        t = _median_time(lambda: harmonic_balance(W, ctrl, scan=scan))
        s = harmonic_balance(W, ctrl, scan=scan).solutions[0]
        print(f"STA general W(s) (4th order), scan={scan!s:5}: median {t * 1e3:7.3f} ms  "
              f"(w = {s.frequency:.4f}, A = {s.amplitude:.4g})")


def bench_python_control() -> None:
    try:
        import control
    except ImportError:
        print("python-control not importable: skipping the comparison (pip install control)")
        return
    print(f"\nrelay loop 1/(s (mu s+1)^2), M = 1; python-control {control.__version__}")
    print(f"{'mu':>7} | {'ours ms':>8} {'found':>6} {'w':>10} | {'p-c ms':>8} {'found':>6} {'w':>10}")
    relay = control.relay_hysteresis_nonlinearity(1.0, 1e-12)  # b -> 0: the ideal relay 4/(pi A) to 1e-24
    for mu in (1.0, 0.1, 0.01, 0.001):
        loop = Loop.second_order_actuator(mu)
        t_ours = _median_time(lambda: harmonic_balance(loop, FirstOrderSMC(1.0)), 50)
        sols = harmonic_balance(loop, FirstOrderSMC(1.0)).solutions
        H = control.tf([1.0], [mu * mu, 2 * mu, 1.0, 0.0])
        amps = np.geomspace(1e-5, 1e2, 80)  # covers A = 2 mu / pi for every mu

        def pc():
            with warnings.catch_warnings():
                warnings.simplefilter("ignore")
                return control.describing_function_response(H, relay, amps)

        t0 = time.perf_counter()
        r = pc()
        t_pc = time.perf_counter() - t0
        inter = [] if r.intersections is None else list(r.intersections)
        hit = [w for _, w in inter if abs(w * mu - 1) < 1e-2]
        print(f"{mu:7g} | {t_ours * 1e3:8.3f} {'yes' if sols else 'no':>6} {sols[0].frequency if sols else float('nan'):10.4g}"
              f" | {t_pc * 1e3:8.1f} {'yes' if hit else 'no':>6} {hit[0] if hit else float('nan'):10.4g}")


if __name__ == "__main__":
    bench_sta()
    bench_python_control()
