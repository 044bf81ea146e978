"""Kernel speed, measured side by side in one run.

Problem: super-twisting (k1 = 1.5 sqrt(10), k2 = 11) on 1/(s (mu s + 1)^2), mu = 0.01, with
F = sin(10 t). Prints

* steps/s of the kernel for one loop and per loop-step for batches of 64 and 1024 loops;
* the time per step against a plain C RK4 loop of the same equations (gcc -O3, compiled here);
* the time against scipy.integrate.solve_ivp (DOP853, switching located by its event finder)
  reaching the same accuracy on the same problem.

Targets: one loop <= 2x the C loop's time per step; a batch of 64 >= 1.5x faster per loop-step
than one loop; >= 20x faster than solve_ivp at equal accuracy.

Run: ``python benchmarks/bench_kernel.py``.
"""

from __future__ import annotations

import copy
import math
import os
import shutil
import subprocess
import tempfile
import time

import numpy as np
from scipy.integrate import solve_ivp

from chatter_gym import Disturbance, Loop, SuperTwisting
from chatter_gym.sim import LoopBatch

MU, K1, K2, OMEGA = 0.01, 1.5 * math.sqrt(10.0), 11.0, 10.0
LOOP, CTRL, DIST = Loop.second_order_actuator(MU), SuperTwisting(K1, K2), Disturbance(1.0, OMEGA)

C_SOURCE = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include <time.h>
static void f(const double *z, double t, double *dz) {
  const double mu = %(mu).17g, k1 = %(k1).17g, k2 = %(k2).17g, Om = %(Om).17g;
  double s = z[0] > 0 ? 1.0 : -1.0;
  double u = -k1 * sqrt(fabs(z[0])) * s + z[3];
  dz[0] = z[1] + sin(Om * t); dz[1] = z[2]; dz[2] = (u - z[1] - 2 * mu * z[2]) / (mu * mu); dz[3] = -k2 * s;
}
int main(int argc, char **argv) {
  long N = atol(argv[1]); double h = atof(argv[2]);
  double z[4] = {1, 0, 0, 0}, k1[4], k2[4], k3[4], k4[4], y[4];
  struct timespec a, b; clock_gettime(CLOCK_MONOTONIC, &a);
  for (long k = 0; k < N; k++) {
    double t = k * h; int q;
    f(z, t, k1); for (q = 0; q < 4; q++) y[q] = z[q] + 0.5 * h * k1[q];
    f(y, t + 0.5 * h, k2); for (q = 0; q < 4; q++) y[q] = z[q] + 0.5 * h * k2[q];
    f(y, t + 0.5 * h, k3); for (q = 0; q < 4; q++) y[q] = z[q] + h * k3[q];
    f(y, t + h, k4); for (q = 0; q < 4; q++) z[q] += h / 6 * (k1[q] + 2 * k2[q] + 2 * k3[q] + k4[q]);
  }
  clock_gettime(CLOCK_MONOTONIC, &b);
  printf("%%.6e %%.17g\n", ((b.tv_sec - a.tv_sec) + 1e-9 * (b.tv_nsec - a.tv_nsec)) / N, z[0]);
  return 0;
}
"""


def kernel_ns_per_step(n_loops: int, seconds: float = 5.0) -> float:
    b = LoopBatch([LOOP] * n_loops, CTRL, DIST)
    b.advance(seconds, measure_from=np.inf)  # compile, start the thread pool, leave the transient
    steps = int(round(seconds / b.dt[0]))
    t = time.perf_counter()
    b.advance(seconds, measure_from=np.inf)
    return (time.perf_counter() - t) / (steps * n_loops) * 1e9


def c_ns_per_step(dt: float, steps: int = 5_000_000) -> float | None:
    gcc = shutil.which("gcc")
    if gcc is None:
        return None
    with tempfile.TemporaryDirectory() as d:
        src, exe = os.path.join(d, "rk4.c"), os.path.join(d, "rk4")
        with open(src, "w") as fh:
            fh.write(C_SOURCE % {"mu": MU, "k1": K1, "k2": K2, "Om": OMEGA})
        subprocess.run([gcc, "-O3", src, "-o", exe, "-lm"], check=True)
        best = min(float(subprocess.run([exe, str(steps), repr(dt)], capture_output=True, text=True,
                                        check=True).stdout.split()[0]) for _ in range(3))
    return best * 1e9


def _ivp(batch: LoopBatch, T: float, rtol: float):
    """solve_ivp on the same realisation, restarted at each switch its event finder locates."""
    A, Bu, Bf, C = batch.A[0], batch.Bu[0], batch.Bf[0], batch.C[0]
    n = A.shape[0]
    z = batch.X[0].copy()
    s = 1.0 if C @ z[:n] >= 0 else -1.0
    t0 = 0.0
    nfev = 0
    while t0 < T:
        def rhs(t, y, s=s):
            sig = C @ y[:n]
            u = -K1 * s * math.sqrt(max(s * sig, 0.0)) + y[n]
            return np.append(A @ y[:n] + Bu * u + Bf * math.sin(OMEGA * t), -K2 * s)

        def ev(t, y):
            return C @ y[:n]
        ev.terminal, ev.direction = True, -s
        sol = solve_ivp(rhs, (t0, T), z, method="DOP853", rtol=rtol, atol=rtol * 1e-3, events=ev)
        nfev += sol.nfev
        z = sol.y[:, -1]
        t0 = sol.t[-1]
        if sol.status == 1:
            s = -s
    return z, nfev


def main() -> None:
    print("kernel: STA on 1/(s(mu s+1)^2), mu = 0.01, F = sin(10 t)")
    one = kernel_ns_per_step(1)
    b64 = kernel_ns_per_step(64, 1.0)
    b1024 = kernel_ns_per_step(1024, 0.2)
    dt = LoopBatch(LOOP, CTRL, DIST).dt[0]
    c = c_ns_per_step(dt)
    print(f"{'case':34s} {'ns/loop-step':>13s} {'Msteps/s':>9s} {'ratio':>18s}")
    print(f"{'kernel, 1 loop':34s} {one:13.1f} {1e3 / one:9.2f}")
    print(f"{'kernel, batch of 64':34s} {b64:13.1f} {1e3 / b64:9.2f} {one / b64:10.2f}x vs 1 loop")
    print(f"{'kernel, batch of 1024':34s} {b1024:13.1f} {1e3 / b1024:9.2f} {one / b1024:10.2f}x vs 1 loop")
    if c is None:
        print("plain C RK4: gcc not found, skipped")
    else:
        print(f"{'plain C RK4 (gcc -O3, sign in stages)':34s} {c:13.1f} {1e3 / c:9.2f} "
              f"{one / c:10.2f}x C's time (target <= 2)")

    # equal accuracy against solve_ivp: final state after T, against the kernel at dt/16. T is
    # short (about 2 chattering periods) because this disturbed loop is chaotic: over longer
    # horizons a 1e-15 perturbation grows to O(1) (tests/sim/test_sim_convergence.py), and the
    # comparison would measure the dynamics instead of the integrators.
    base = LoopBatch(LOOP, CTRL, DIST)
    T = round(0.25 / base.dt[0]) * base.dt[0]  # on the grid of every step compared
    ref = copy.deepcopy(base)
    ref.dt = base.dt / 16
    ref.advance(T, measure_from=np.inf)
    ours = copy.deepcopy(base)
    t = time.perf_counter()
    ours.advance(T, measure_from=np.inf)
    t_ours = time.perf_counter() - t
    scale = np.abs(ref.X[0]).max()
    err_ours = np.abs(ours.X[0] - ref.X[0]).max() / scale
    for rtol in (1e-6, 1e-8, 1e-9, 1e-10, 1e-11, 1e-12):
        t = time.perf_counter()
        z, nfev = _ivp(base, T, rtol)
        t_ivp = time.perf_counter() - t
        err_ivp = np.abs(z - ref.X[0]).max() / scale
        if err_ivp <= err_ours:
            break
    print(f"equal accuracy over {T} s: kernel error {err_ours:.1e} in {t_ours * 1e3:.2f} ms; solve_ivp "
          f"(DOP853, rtol {rtol:g}, {nfev} evaluations) error {err_ivp:.1e} in {t_ivp * 1e3:.0f} ms: "
          f"{t_ivp / t_ours:.0f}x faster (target >= 20)")


if __name__ == "__main__":
    main()
