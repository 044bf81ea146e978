"""The orbits' error estimates on random loops (README.md, "Error estimates on random loops"):
``python -m studies.orbits.estimate_study``.

First the locked levels at rtol 1e-8 against rtol 1e-11 on every random loop; then the default
``orbit`` (shooting, its step-doubling estimate) at rtol 1e-8 on the random loops
of the first seed, against the relay's closed form (their controller a relay) and against the locked
levels at rtol 1e-11 (STA and PFSM). Then the locked levels' own estimate: for each of 120 random
loops (seeds 101, 202, 303; four shapes: paper 000's 1/s under 1/(mu s + 1)^2, a plant with a zero
under a first-order actuator, a third-order plant, an integrator with a lag under an underdamped
actuator; super-twisting or PFSM at rho = 1/2, gains over a decade and more) it solves nine locked
levels from the first (:func:`.level_study.levels`, Newton to 1e-13), takes their full extrapolant
as the truth, and replays the stopping rule of :func:`.phase_lock.locked_levels` at rtol 1e-6, 1e-8
and 1e-10 (levels until the estimate plus the Newton term is below rtol) with the table's estimate
(:func:`.extrapolation.extrapolated`) and with the guarded one (:func:`.extrapolation.guarded`, at
SAFETY and at 1): how many loops' errors exceed their estimate (where the error is 30 times above
the truth's own estimate), by how much at worst, and the mean number of levels. Last, the random
loops that have no describing-function balance (the compiled path's NewtonFailed): what a simulation
from x0 = 1 does on them over 200 s (:func:`unbalanced_check`).
"""

from __future__ import annotations

import numpy as np

from chatter_gym.orbits import NewtonFailed, orbit
from chatter_gym.orbits._compiled.extrapolation import extrapolated, guarded
from chatter_gym.orbits._compiled.orbit import LOCKED_STEPS, _Packed, newton_tol
from chatter_gym.orbits._compiled.phase_lock import EXPONENTS, NEXT_ORDER, SAFETY, newton_term
from chatter_gym.orbits._compiled.quantities import QUANTITIES
from chatter_gym.orbits._compiled.shooting import resolved
from chatter_gym.params import FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from chatter_gym.sim import simulate

from .level_study import levels

SEEDS, PER_SEED, LEVELS, TOP = (101, 202, 303), 40, 9, 1 << 16
#: unbalanced_check: the simulation's length, and the amplitudes below and above which it decayed or grew
SIM_TIME, DECAYED, GREW = 200.0, 1e-6, 1e3
RTOLS = (1e-6, 1e-8, 1e-10)


def random_loop(rng):
    """(loop, controller) of one of the four shapes of the module docstring (the draws in the order of
    the sweep that found the loop of ``tests/orbits/test_orbits_locked.py``'s sign-change test)."""
    kind = rng.integers(4)
    if kind == 0:
        loop = Loop.second_order_actuator(10 ** rng.uniform(-3, 0))
    elif kind == 1:
        b0, a1, a0, mu = rng.uniform(0.2, 3), rng.uniform(0.1, 3), rng.uniform(0.1, 3), 10 ** rng.uniform(-2.5, -0.5)
        loop = Loop.from_coefficients((1.0, b0), (1.0, a1, a0), (1.0,), (mu, 1.0))
    elif kind == 2:
        a, mu = rng.uniform(0.2, 3, size=3), 10 ** rng.uniform(-2.5, -0.5)
        loop = Loop.from_coefficients((1.0,), (1.0, *a), (1.0,), (mu * mu, 2 * mu, 1.0))
    else:
        tau, mu, zeta = rng.uniform(0.05, 2), 10 ** rng.uniform(-2.5, -0.5), rng.uniform(0.3, 1)
        loop = Loop.from_coefficients((1.0,), (tau, 1.0, 0.0), (1.0,), (mu * mu, 2 * zeta * mu, 1.0))
    if rng.uniform() < 0.8:
        return loop, SuperTwisting(10 ** rng.uniform(-0.5, 1.3), 10 ** rng.uniform(-0.5, 1.5))
    return loop, PowerFractional(10 ** rng.uniform(-0.5, 1), 0.5)


def random_loops(seed: int, n: int = PER_SEED):
    """The first n (loop, controller, rng) of ``seed``: the generator is shared, so that a caller's own
    draws between two loops (shooting_check's relay gains) come in the sweep's order."""
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield (*random_loop(rng), rng)


def tables() -> list[np.ndarray]:
    """The nine-level tables (levels, T / amplitude / power / first harmonic) of the random loops that
    have a stable orbit from the describing-function balance."""
    out = []
    for seed in SEEDS:
        for loop, ctrl, _ in random_loops(seed):
            try:
                period = orbit(loop, ctrl, method="compiled", rtol=1e-6).period
                n0 = int(resolved(_Packed(loop, ctrl).rows[0], period, LOCKED_STEPS, TOP))
                rows = levels(loop, ctrl, min(n0 << (LEVELS - 1), TOP))
            except NewtonFailed:  # no describing-function balance, or none stable
                continue
            if len(rows) == LEVELS and np.all(np.isfinite(rows)):
                out.append(rows)
    return out


def _estimate(rows, rule: str, safety: float):
    exps = np.asarray(EXPONENTS, dtype=float)
    if rule == "table":
        value, err, _ = extrapolated(rows, exps, NEXT_ORDER)
    else:
        value, err = guarded(rows, exps, NEXT_ORDER, safety)
    return value, err / np.abs(value)


def replay(rows, rule: str, safety: float, rtol: float):
    """(levels used, true error / estimate, worst over the quantities, or 0 where the truth is too
    close to tell) of the stopping rule at rtol."""
    truth, truth_err = _estimate(rows, "table", 1.0)  # every level's extrapolant and its own estimate
    for n in range(4, len(rows) - 1):
        value, est = _estimate(rows[:n], rule, safety)
        est = est + newton_term(n, newton_tol(rtol))
        if np.max(est) <= rtol:
            break
    true = np.abs(value / truth - 1)
    return n, (float(np.max(true / est)) if np.max(true) > 30 * np.max(truth_err) else 0.0)


def shooting_check(seed: int, relays: bool, n: int = PER_SEED) -> list[float]:
    """The default ``orbit`` (shooting from a simulation from x0 = 1) at rtol 1e-8 on the random loops
    of ``seed`` (their controller replaced by a relay, FOSMC with or without hysteresis, for
    ``relays``) against the relay's closed form or the locked levels at rtol 1e-11: for each loop
    where both exist and are the same orbit, the largest over the quantities of the distance over
    the two estimates, and the largest difference of the multipliers' moduli."""
    ratios = []
    for loop, ctrl, rng in random_loops(seed, n):
        if relays:
            ctrl = FirstOrderSMC(10 ** rng.uniform(-0.5, 0.5), hysteresis=float(rng.choice([0.0, 10 ** rng.uniform(-3, -1)])))
        try:
            truth = (orbit(loop, ctrl, method="exact", x0=1.0) if relays
                     else orbit(loop, ctrl, method="compiled", rtol=1e-11))
            o = orbit(loop, ctrl, rtol=1e-8)
        except NewtonFailed:  # no orbit from the balance, or the simulation does not settle
            continue
        if abs(o.period / truth.period - 1) > 1e-4:  # another orbit (several are stable)
            continue
        moduli = [np.sort(np.abs(x.multipliers)) for x in (o, truth)]
        ratios.append((max(abs(getattr(o, k) / getattr(truth, k) - 1) / (o.error[k] + truth.error[k]) for k in QUANTITIES),
                       float(np.max(np.abs(moduli[0] - moduli[1]))) if moduli[0].size == moduli[1].size else np.nan))
    return ratios


def locked_check(seed: int, n: int = PER_SEED) -> list[float]:
    """The locked levels at rtol 1e-8 against themselves at rtol 1e-11 on the random loops of ``seed``:
    for each loop with an orbit, the largest over the quantities of the distance over the two estimates."""
    ratios = []
    for loop, ctrl, _ in random_loops(seed, n):
        try:
            fine = orbit(loop, ctrl, method="compiled", rtol=1e-11)
            o = orbit(loop, ctrl, method="compiled", rtol=1e-8)
        except NewtonFailed:
            continue
        ratios.append(max(abs(getattr(o, k) / getattr(fine, k) - 1) / (o.error[k] + fine.error[k]) for k in QUANTITIES))
    return ratios


def unbalanced_check(seed: int, n: int = PER_SEED) -> dict[str, int]:
    """The random loops of ``seed`` without a describing-function balance (``orbit(method="compiled")``
    raises NewtonFailed), counted by what a simulation from x0 = 1 over :data:`SIM_TIME` does: its last
    window's amplitude below :data:`DECAYED` (decays: a sliding mode, no chattering), diverged or above
    :data:`GREW` (grows), or neither (a chattering orbit the balance misses)."""
    counts = {"decays": 0, "grows": 0, "neither": 0}
    for loop, ctrl, _ in random_loops(seed, n):
        try:
            orbit(loop, ctrl, method="compiled", rtol=1e-6)
            continue
        except NewtonFailed:
            pass
        r = simulate(loop, ctrl, x0=1.0, t_final=SIM_TIME)
        key = "grows" if r.diverged or r.amplitude > GREW else "decays" if r.amplitude < DECAYED else "neither"
        counts[key] += 1
    return counts


def main() -> None:
    r = np.array([x for seed in SEEDS for x in locked_check(seed)])
    print(f"locked levels at rtol 1e-8 against rtol 1e-11 on {len(r)} random loops: distance above the two "
          f"estimates on {int(np.sum(r > 1))}, largest ratio {r.max():.2f}, median {np.median(r):.2f}")
    for relays in (True, False):
        r, lam = np.array(shooting_check(SEEDS[0], relays)).T
        what = "relays, against the closed form" if relays else "STA and PFSM, against the locked levels at 1e-11"
        print(f"shooting at rtol 1e-8 on {len(r)} random loops ({what}): distance above the two estimates on "
              f"{int(np.sum(r > 1))}, largest ratio {r.max():.2f}, median {np.median(r):.2f}; multipliers' moduli "
              f"within {np.nanmax(lam):.1e}")
    rows = tables()
    print(f"{len(rows)} random loops with a stable orbit, levels N0 ... 2^{LEVELS - 1} N0 per half period")
    for rtol in RTOLS:
        for rule, safety in (("table", 1.0), ("guarded", 1.0), ("guarded", SAFETY)):
            runs = [replay(r, rule, safety, rtol) for r in rows]
            ratios = np.array([x for _, x in runs])
            print(f"  rtol {rtol:.0e}, {rule:7s} x{safety:g}: estimate exceeded on {int(np.sum(ratios > 1)):2d} "
                  f"(worst {ratios.max():.2f}x), mean levels {np.mean([n for n, _ in runs]):.2f}")
    counts = [unbalanced_check(seed) for seed in SEEDS]
    total = {k: sum(c[k] for c in counts) for k in counts[0]}
    print(f"{sum(total.values())} of {len(SEEDS) * PER_SEED} random loops without a describing-function balance: "
          f"the simulation from x0 = 1 over {SIM_TIME:g} s decays below {DECAYED:g} on {total['decays']}, grows past "
          f"{GREW:g} or diverges on {total['grows']}, neither on {total['neither']}")


if __name__ == "__main__":
    main()
