"""One exact orbit against the long simulation that gives the same metrics to 1e-6 (issue 13).

For each case, the reference is :func:`chatter_gym.orbits.orbit` at its default tolerance (step
doubling to a Richardson error < 1e-10). Timed side by side in this run (best of 3, after a warm-up
that compiles the kernel):

* ``orbit``: the orbit to rtol 1e-7 (metrics within 1e-6 of the reference), guess from a simulation;
* ``orbit (HB guess)``: the same from the harmonic-balance solution (no simulation at all);
* ``simulation``: the cheapest :func:`chatter_gym.sim.simulate` setting, over step divisors 1, 2, 4
  and transient tolerances 1e-7, 1e-8, 1e-9, whose amplitude, frequency, power and first harmonic
  all agree with the reference to 1e-6.

Goal: orbit >= 10x faster than the simulation. Run: ``python benchmarks/bench_orbit.py``.
"""

from __future__ import annotations

import math
import time

from chatter_gym.hb import harmonic_balance
from chatter_gym.orbits import orbit
from chatter_gym.params import FirstOrderSMC, Loop, SuperTwisting
from chatter_gym.sim import simulate, step_size

#: (label, loop, controller, x0 of the simulations). The last case is near the fold of docs/orbits.md
#: (largest multiplier 0.976): the simulation's transient is long there; 002's loops have multipliers
#: ~0.9 (0.908 STA, 0.938 relay).
FOLD_LOOP = Loop.from_coefficients([1.0], [1.0, 2.4, 2.8, 2.4, 1.0])
CASES = [("STA k1=1.5 sqrt(10), k2=11, mu=0.01 (000 Table II)", Loop.second_order_actuator(0.01),
          SuperTwisting(1.5 * math.sqrt(10.0), 11.0), 1.0),
         ("STA k1=2.127 sqrt(60), k2=66, mu=0.1768 (000 Table V)", Loop.second_order_actuator(0.1768),
          SuperTwisting(2.127 * math.sqrt(60.0), 66.0), 1.0),
         ("FOSMC M=1, hysteresis 0.01, mu=0.1", Loop.second_order_actuator(0.1),
          FirstOrderSMC(1.0, hysteresis=0.01), 1.0),
         ("STA 0.6/0.8 on 002's (s+1)/(s^2+s+1), 1/(0.01s+1)", Loop.from_coefficients(
             (1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (0.01, 1.0)), SuperTwisting(0.6, 0.8), 1.0),
         ("relay on 002's plant, 1/(1e-4 s^2+0.01s+1)", Loop.from_coefficients(
             (1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (1e-4, 0.01, 1.0)), FirstOrderSMC(1.0), 1.0),
         ("FOSMC hysteresis 1.4448 near the fold", FOLD_LOOP, FirstOrderSMC(1.0, hysteresis=1.4448), 3.0)]
QTY = ("amplitude", "frequency", "power", "first_harmonic")
TOL = 1e-6


def best_of(f, n=3):
    best, out = math.inf, None
    for _ in range(n):
        t = time.perf_counter()
        out = f()
        best = min(best, time.perf_counter() - t)
    return best, out


def worst_error(r, ref) -> float:
    return max(abs(getattr(r, k) / getattr(ref, k) - 1) for k in QTY)


def cheapest_simulation(loop, ctrl, ref, x0):
    h = step_size(loop)
    tried = []
    for div in (1, 2, 4):
        for rtol in (1e-7, 1e-8, 1e-9):
            t, s = best_of(lambda: simulate(loop, ctrl, dt=h / div, rtol=rtol, x0=x0), 1)
            tried.append((t, div, rtol, worst_error(s, ref)))
    ok = [x for x in tried if x[3] <= TOL]
    return (min(ok) if ok else None), tried


def main() -> None:
    print(f"{'case':54s} {'orbit s':>9s} {'err':>8s} {'HB-guess s':>10s} {'sim s':>8s} {'sim err':>8s} "
          f"{'sim setting':>16s} {'ratio':>7s}")
    for label, loop, ctrl, x0 in CASES:
        ref = orbit(loop, ctrl, x0=x0)  # also the warm-up that compiles the kernel
        t_orb, o = best_of(lambda: orbit(loop, ctrl, rtol=1e-7, x0=x0))
        sol = max(harmonic_balance(loop, ctrl).solutions, key=lambda p: p.amplitude)
        t_hb, o_hb = best_of(lambda: orbit(loop, ctrl, rtol=1e-7, guess=sol))
        best, tried = cheapest_simulation(loop, ctrl, ref, x0)
        if best is None:
            print(f"{label:54s} {t_orb:9.3f} {worst_error(o, ref):8.1e} {t_hb:10.3f}   no simulation setting within "
                  f"{TOL:g} (best {min(x[3] for x in tried):.1e})")
            continue
        t_sim, div, rtol, err = best
        t_sim = best_of(lambda: simulate(loop, ctrl, dt=step_size(loop) / div, rtol=rtol, x0=x0))[0]
        print(f"{label:54s} {t_orb:9.3f} {worst_error(o, ref):8.1e} {t_hb:10.3f} {t_sim:8.3f} {err:8.1e} "
              f"{f'dt/{div}, rtol {rtol:g}':>16s} {t_sim / min(t_orb, t_hb):7.1f}x")
    print(f"ratio = simulation time / faster orbit time (goal >= 10x); every error is the worst relative "
          f"difference over {', '.join(QTY)} to the orbit converged to 1e-10. The simulation setting is chosen "
          f"with that orbit as the oracle: a simulation-only user would also need a run at half the step to "
          f"know the error, which this timing leaves out.")


if __name__ == "__main__":
    main()
