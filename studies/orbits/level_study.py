"""The phase-locked levels' error series, measured (README.md, "Phase-locked levels"):
``python -m studies.orbits.level_study``.

For the three STA cases of the orbit benchmark it solves the locked levels 16 ... 1024 steps per half
period and prints, for each of T, amplitude, power and first harmonic, the relative distance of each
level (raw), of the column with h^1.5 eliminated and of the column with h^1.5 and h^2.5 eliminated to
the last entry of the last column, with the ratios of successive differences; then the compiled orbit
at rtol 1e-6, 1e-8 and 1e-10: its finest level and its error estimate against that distance; then
the locked levels at rtol 1e-6 stopped after three levels (16 ... 64) and after four (... 128):
their kernel steps, error estimate and distance (the fewest steps an orbit to 1e-6 with a bounded
error takes this way; README.md, "Benchmark").
"""

from __future__ import annotations

import math

import numpy as np

from chatter_gym.orbits import NewtonFailed, orbit
from chatter_gym.orbits._compiled.extrapolation import richardson_table
from chatter_gym.orbits._compiled.orbit import FIRST_LEVELS, LOCKED_STEPS, MAXITER, _Packed, locked_solve, newton_tol
from chatter_gym.orbits._compiled.phase_lock import EXPONENTS, locked_levels
from chatter_gym.orbits._compiled.shooting import OK, STATUS_MESSAGES
from chatter_gym.params import Loop, SuperTwisting

CASES = [("000 Table II", Loop.second_order_actuator(0.01), SuperTwisting(1.5 * math.sqrt(10.0), 11.0)),
         ("000 Table V", Loop.second_order_actuator(0.1768), SuperTwisting(2.127 * math.sqrt(60.0), 66.0)),
         ("002's STA loop", Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (0.01, 1.0)),
          SuperTwisting(0.6, 0.8))]
NAMES = ("T", "amplitude", "power", "first_harmonic")
COLUMNS = (0, 2, 3, 4)  # of the levels' values: T, (markers' period), amplitude, power, first harmonic


def levels(loop, ctrl, top: int = 1024) -> np.ndarray:
    """The locked levels LOCKED_STEPS ... top of the loop's orbit (every level: rtol 0), values (levels, 4)."""
    o = orbit(loop, ctrl, method="compiled", rtol=1e-6)
    rows, *_ = locked_solve(_Packed(loop, ctrl), ctrl, np.append(o.state, o.period), LOCKED_STEPS, 0.0, top)
    return rows[:, COLUMNS]


def few_levels(loop, ctrl, top: int, rtol: float = 1e-6):
    """The locked levels of :func:`.locked_orbit.locked_solve` at ``rtol`` with ``max_steps`` = top,
    started on the compiled orbit at ``rtol`` (its state and period: no Newton from a guess is counted):
    (finest N, kernel steps, error estimate (4,), extrapolant (4,): T, amplitude, power, first harmonic)."""
    o = orbit(loop, ctrl, method="compiled", rtol=rtol)
    p = _Packed(loop, ctrl)
    status, N, _, _, value, err, _, _, steps = locked_levels(p.rows, p.bound, p.n, p.has_v, p.k2,
                                                             np.append(o.state, o.period), LOCKED_STEPS,
                                                             FIRST_LEVELS, rtol, top, newton_tol(rtol), MAXITER,
                                                             p.generic)
    if status != OK:
        raise NewtonFailed(f"locked levels to {top} steps per half period: {STATUS_MESSAGES[status]}")
    return int(N), int(steps), err, value[list(COLUMNS)]


def _line(label: str, xs) -> str:
    return f"    {label:<14s}" + " ".join(f"{x:9.1e}" for x in xs)


def main() -> None:
    for label, loop, ctrl in CASES:
        rows = levels(loop, ctrl)
        cols = richardson_table(rows, EXPONENTS)
        ref = cols[-1][-1]
        Ns = LOCKED_STEPS << np.arange(len(rows))
        print(f"{label}: locked levels N = {', '.join(map(str, Ns))} per half period")
        for i, name in enumerate(NAMES):
            print(f"  {name}")
            for k, col in enumerate(cols):
                what = ("raw", "-h^1.5", "-h^1.5,h^2.5")[k]
                print(_line(what, np.abs(col[:, i] / ref[i] - 1)))
                d = np.abs(np.diff(col[:, i]))
                print(_line("  ratios", d[:-1] / d[1:]))
        for rtol in (1e-6, 1e-8, 1e-10):
            o = orbit(loop, ctrl, method="compiled", rtol=rtol)
            true = [abs(getattr(o, k) / r - 1) for k, r in zip(("period", "amplitude", "power", "first_harmonic"), ref)]
            est = [o.error[k] for k in ("period", "amplitude", "power", "first_harmonic")]
            print(f"  rtol {rtol:.0e}: finest N = {o.steps}; error estimate {max(est):.1e}, distance to the "
                  f"1024-level extrapolant {max(true):.1e}")
        for top in (64, 128):
            N, steps, est, value = few_levels(loop, ctrl, top)
            print(f"  rtol 1e-6 stopped at N = {N}: {steps} kernel steps, error estimate {np.max(est):.1e}, "
                  f"distance {np.max(np.abs(value / ref - 1)):.1e}")
        print()


if __name__ == "__main__":
    main()
