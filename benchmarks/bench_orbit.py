"""One exact orbit against the cheapest long simulation that gives the same metrics to 1e-6 (issue 13).

For each case, the reference is :func:`chatter_gym.orbits.orbit` at its default tolerance (step
doubling to an error estimate < 1e-10; the STA orbits stop at ``max_steps`` with ~1e-9, their
grid-phase part, studies/orbits/README.md). Timed side by side in this run, best of ``REPEAT`` runs (and
of at least 0.1 s of them), after a warm-up that compiles the kernel (compile time is excluded on
both sides):

* ``orbit (sim guess)``: ``orbit(rtol=1e-6)`` from its default guess, a simulation that settles to 1e-4;
* ``orbit (HB guess)``: ``harmonic_balance`` (timed too) and ``orbit(rtol=1e-6)`` from its stable solution
  of largest amplitude: no simulation at all;
* ``compiled``: ``orbit(rtol=1e-6, method="compiled")``, shooting in one numba call over the kernel
  (:mod:`chatter_gym.orbits._compiled`; for STA phase-locked levels, extrapolated,
  :mod:`chatter_gym.orbits._compiled.phase_lock`) from the describing-function balance (for STA in numba,
  else ``harmonic_balance``, timed): no simulation;
* ``exact()``, ``exact (sim guess)``, ``exact (HB guess)``, relays only (FOSMC without boundary layer):
  ``orbit(method="exact")``, the closed form of :mod:`chatter_gym.hb.relay_orbit`, from its own
  start (no guess, no ``x0``: the relay's describing-function frequencies, located in numba by
  :mod:`chatter_gym.orbits._start`) and from the same two guesses as above (HB's solve timed too);
* ``simulation``: the cheapest :func:`chatter_gym.sim.simulate` setting (fewest kernel steps), over step
  divisors 1, 2, 4, transient tolerances 1e-7, 1e-8, 1e-9 and windows of 5, 10, 20 periods, whose
  amplitude, frequency, power and first harmonic all agree with the reference to 1e-6.

An orbit counts only if its own metrics are within 1e-6 of the reference too (it is the same orbit:
near a fold, HB's guess can lead Newton to the unstable orbit beside the stable one). The orbit's
accuracy comes from its own Richardson estimate; the simulation setting is picked with the reference
as the oracle, which a simulation-only user does not have. ``steps``/``calls``: kernel steps and
kernel calls of one run (counted in an untimed pass). The ratios come from the fastest valid orbit
variant and the simulation timed once more, in alternating blocks (:func:`best_of_pair`: each side
timed alone caught the machine in different spells, 6.7x and 10.1x for one case in two runs), and
the ``sim`` column is that time. Beside the ratio of wall-clock times, the ratio of
CPU times (on a loaded machine the long simulation waits for a core more often than the short orbit
runs, so best-of-N wall-clock times favour the orbit) and of kernel steps (the work without either
side's fixed costs). Goal: ratio >= 10.
Every kernel call runs on one thread (``--pool``: on the thread pool where a call is big enough,
:mod:`chatter_gym.sim.threads`). The orbit's calls hold enough rows for the pool and the
one-loop simulation's do not, so on a machine with a free core the pool makes the orbit's wall time
shorter and its CPU time longer (the pool's threads), and the CPU ratio would compare two cores'
time with one's.
Run: ``python benchmarks/bench_orbit.py [--repeat N] [--pool]``.
"""

from __future__ import annotations

import math
import time
from contextlib import contextmanager

import numpy as np

from chatter_gym.hb import harmonic_balance
from chatter_gym.orbits import NewtonFailed, orbit
from chatter_gym.orbits._compiled import orbit as compiled_orbit
from chatter_gym.orbits._relay import is_relay
from chatter_gym.params import FirstOrderSMC, Loop, SuperTwisting
from chatter_gym.sim import LoopBatch, simulate, step_size, threads

#: (label, loop, controller, x0 of the simulations). The last case is near the fold of studies/orbits/README.md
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
REPEAT = 5
#: the compiled paths' numba entry points, each returning the kernel steps it ran last
NUMBA_CALLS = ((compiled_orbit, ("core_levels", "fd_jacobian", "phase_probe", "section_runs", "locked_levels")),)
#: best_of runs a call at least REPEAT times and until this many seconds have passed (at most MAX_RUNS)
MIN_TOTAL, MAX_RUNS = 0.1, 1000
#: best_of_pair's blocks, in seconds of one side's runs
BLOCK = 0.01


def one_thread(pin: bool = True) -> None:
    """Every kernel call on one thread (``pin``), or on the thread pool where a call is big enough."""
    threads.set_threads(1 if pin else threads.numba.get_num_threads())


def best_of(f, n=None):
    """``((wall, cpu), last result)``: the best wall-clock time and the best CPU time of the process
    (``time.process_time``: without the time it waited for a core, which on a loaded machine penalises
    long runs more than short ones; all threads' CPU is counted) over n runs, and more until the runs
    took :data:`MIN_TOTAL` seconds (as ``timeit``'s autorange: the minimum of five runs of a 0.2 ms
    call caught a slow spell of the machine in one run of 2026-12-22, 9.0x where 11.7x was typical)."""
    wall = cpu = math.inf
    out = None
    runs, start = 0, time.perf_counter()
    while runs < (n or REPEAT) or (time.perf_counter() - start < MIN_TOTAL and runs < MAX_RUNS):
        w, c, out = _timed(f)
        wall, cpu = min(wall, w), min(cpu, c)
        runs += 1
    return (wall, cpu), out


def _timed(f):
    """(wall-clock time, CPU time, result) of one call."""
    t, c = time.perf_counter(), time.process_time()
    out = f()
    return time.perf_counter() - t, time.process_time() - c, out


def best_of_pair(f, g):
    """:func:`best_of` of f and of g in alternating blocks (f for :data:`BLOCK` seconds, at least one
    run, then g, ...) until each ran REPEAT times and g for :data:`MIN_TOTAL` seconds: the two best
    times then come from the same spells of the machine, so their ratio does not depend on how loaded
    it was when each was timed (two runs of 2026-12-22, each side timed alone, gave 6.7x and 10.1x
    for one case), and each block's later runs are warm, as in :func:`best_of` (single calls
    alternated ran the short orbit cold after the simulation's, 0.1-0.25 ms slower)."""
    best = {f: [math.inf, math.inf, 0], g: [math.inf, math.inf, 0]}
    spent = 0.0
    while min(best[f][2], best[g][2]) < REPEAT or (spent < MIN_TOTAL and best[g][2] < MAX_RUNS):
        for h in (f, g):
            start = time.perf_counter()
            while True:
                wall, cpu, _ = _timed(h)
                b = best[h]
                b[:] = [min(b[0], wall), min(b[1], cpu), b[2] + 1]
                if time.perf_counter() - start >= BLOCK:
                    break
            if h is g:
                spent += time.perf_counter() - start
    return tuple(best[f][:2]), tuple(best[g][:2])


@contextmanager
def counting():
    """Kernel steps and calls of everything run inside (untimed pass only): LoopBatch.advance wrapped,
    and the compiled shooting's numba calls, which return the steps they ran (one call each)."""
    tally = {"steps": 0, "calls": 0}
    original = LoopBatch.advance
    numba_calls = {(mod, name): getattr(mod, name) for mod, names in NUMBA_CALLS for name in names}

    def counted(self, duration, *args, **kwargs):
        d = np.broadcast_to(np.asarray(duration, dtype=float), (self.N,))
        tally["steps"] += int(np.rint(d / self.dt).sum())
        tally["calls"] += 1
        return original(self, duration, *args, **kwargs)

    def counted_compiled(f):
        def run(*args):
            out = f(*args)
            tally["steps"] += int(out[-1])
            tally["calls"] += 1
            return out
        return run

    LoopBatch.advance = counted
    for (mod, name), f in numba_calls.items():
        setattr(mod, name, counted_compiled(f))
    try:
        yield tally
    finally:
        LoopBatch.advance = original
        for (mod, name), f in numba_calls.items():
            setattr(mod, name, f)


def worst_error(r, ref) -> float:
    if r is None:  # a variant whose Newton failed
        return math.inf
    return max(abs(getattr(r, k) / getattr(ref, k) - 1) for k in QTY)


def hb_orbit(loop, ctrl, method="shooting"):
    sols = harmonic_balance(loop, ctrl).solutions
    stable = [s for s in sols if s.stable] or list(sols)
    try:
        return orbit(loop, ctrl, rtol=TOL, guess=max(stable, key=lambda s: s.amplitude), method=method)
    except (NewtonFailed, ValueError):  # near a fold HB's guess can be far from any orbit: the variant is invalid
        return None


def compiled(loop, ctrl):
    """``orbit(method="compiled")`` from its own start (the describing-function balances)."""
    try:
        return orbit(loop, ctrl, rtol=TOL, method="compiled")
    except (NewtonFailed, ValueError):
        return None


def exact_orbit(loop, ctrl, x0=None):
    """``orbit(method="exact")`` from its own start (``x0=None``) or from a simulation from ``x0``."""
    try:
        return orbit(loop, ctrl, x0=x0, method="exact")
    except (NewtonFailed, ValueError):
        return None


def cheapest_simulation(loop, ctrl, ref, x0):
    """The setting with the fewest kernel steps (then calls) whose metrics are within TOL of the
    reference, chosen from one counted run each (by work, not by a noisy time): (setting, error,
    periods, counts, the call that runs it), or (None, the smallest error) if none is valid."""
    h = step_size(loop)
    tried = []
    for div in (1, 2, 4):
        for rtol in (1e-7, 1e-8, 1e-9):
            for periods in (5, 10, 20):
                with counting() as n:
                    s = simulate(loop, ctrl, dt=h / div, rtol=rtol, periods=periods, x0=x0)
                tried.append((n["steps"], n["calls"], div, rtol, periods, worst_error(s, ref), s, n))
    ok = [x for x in tried if x[5] <= TOL]
    if not ok:
        return None, min(x[5] for x in tried)
    _, _, div, rtol, periods, err, s, n = min(ok, key=lambda x: x[:2])

    def run():
        return simulate(loop, ctrl, dt=step_size(loop) / div, rtol=rtol, periods=periods, x0=x0)

    return (f"dt/{div} rtol {rtol:g} {periods}P", err, s.t_final * s.frequency / (2 * math.pi), n, run), None


HEADER = (f"{'case':52s} {'lam':>5s} | {'orbit(sim)':>10s} {'err':>7s} | {'orbit(HB)':>9s} {'err':>7s} | "
          f"{'compiled':>9s} {'err':>7s} | "
          f"{'exact()':>9s} {'exact(sim)':>10s} {'exact(HB)':>9s} "
          f"{'steps':>6s} {'calls':>5s} | {'sim':>7s} {'err':>7s} {'setting':>19s} {'periods':>7s} {'steps':>6s} "
          f"{'calls':>5s} | {'ratio':>6s} {'cpu':>6s} {'steps':>6s}")
FOOTER = (f"lam: the orbit's largest Floquet multiplier. compiled: orbit(method='compiled'), shooting in one numba "
          f"call from the describing-function balance. exact(), exact(sim), exact(HB): orbit(method='exact'), the "
          f"relay's closed form, from its own start and from the same guesses ('-': not a relay). "
          f"ratio = simulation time / fastest valid orbit time (goal >= 10x), cpu: the same ratio of CPU times, "
          f"steps: of kernel steps; err: worst relative difference "
          f"over {', '.join(QTY)} to the reference orbit "
          f"(estimated error < 1e-10, STA ~1e-9). Orbit steps/calls are those of the faster valid variant.")


def bench_case(label, loop, ctrl, x0) -> dict:
    """Time one case (orbit variants, then the cheapest valid simulation) and return its printed ``line``
    beside the figures: ``lam``, ``periods`` (the simulation's), ``cpu`` and ``steps`` ratios (NaN where
    no simulation or no orbit is valid)."""
    ref = orbit(loop, ctrl, x0=x0)  # also the warm-up that compiles the kernel
    variants = {"sim": lambda: orbit(loop, ctrl, rtol=TOL, x0=x0), "hb": lambda: hb_orbit(loop, ctrl),
                "compiled": lambda: compiled(loop, ctrl)}
    if is_relay(ctrl):  # the closed form (orbit(method="exact")) from the same two guesses
        hb_orbit(loop, ctrl, "exact")  # compiles it
        variants.update(exact=lambda: exact_orbit(loop, ctrl), exact_sim=lambda: exact_orbit(loop, ctrl, x0),
                        exact_hb=lambda: hb_orbit(loop, ctrl, "exact"))
    timed = {k: best_of(f) for k, f in variants.items()}
    valid = {k: t for k, (t, r) in timed.items() if worst_error(r, ref) <= TOL}
    fastest = min(valid, key=lambda k: valid[k][0], default=None)
    with counting() as n_orb:
        if fastest is not None:
            variants[fastest]()

    def cell(k, width):
        if k not in timed:
            return f"{'-':>{width}s}"
        (t, _), r = timed[k]
        return f"{t * 1e3:{width - 2}.2f}ms" if worst_error(r, ref) <= TOL else f"{'invalid':>{width}s}"

    sim, best_err = cheapest_simulation(loop, ctrl, ref, x0)
    head = (f"{label:52s} {ref.spectral_radius:5.3f} | {cell('sim', 10)} {worst_error(timed['sim'][1], ref):7.1e} | "
            f"{cell('hb', 9)} {worst_error(timed['hb'][1], ref):7.1e} | "
            f"{cell('compiled', 9)} {worst_error(timed['compiled'][1], ref):7.1e} | {cell('exact', 9)} {cell('exact_sim', 10)} "
            f"{cell('exact_hb', 9)} "
            f"{n_orb['steps']:6d} {n_orb['calls']:5d} |")
    out = {"lam": ref.spectral_radius, "periods": math.nan, "cpu": math.nan, "steps": math.nan}
    if sim is None or not valid:
        return {**out, "line": f"{head} no valid {'simulation' if sim is None else 'orbit'} "
                               f"(best simulation error {best_err})"}
    setting, err, periods, n_sim, run_sim = sim
    # the ratio from the fastest orbit variant and the simulation timed alternately (best_of_pair)
    best, t_sim = best_of_pair(variants[fastest], run_sim)
    out.update(periods=periods, cpu=t_sim[1] / best[1],
               steps=n_sim["steps"] / n_orb["steps"] if n_orb["steps"] else math.inf)  # the closed form: no steps
    return {**out, "line": f"{head} {t_sim[0] * 1e3:5.2f}ms {err:7.1e} {setting:>19s} {periods:7.0f} "
                           f"{n_sim['steps']:6d} {n_sim['calls']:5d} | {t_sim[0] / best[0]:5.1f}x "
                           f"{out['cpu']:5.1f}x {out['steps']:5.1f}x"}


def main() -> None:
    print(HEADER)
    for case in CASES:
        print(bench_case(*case)["line"], flush=True)
    print(FOOTER)


if __name__ == "__main__":
    import argparse

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=REPEAT, help="best of at least this many runs (more on a loaded machine)")
    ap.add_argument("--pool", action="store_true", help="let the kernel dispatcher use the thread pool")
    args = ap.parse_args()
    REPEAT = max(1, args.repeat)
    one_thread(not args.pool)
    main()
