r"""Verdicts on the disturbed cells of paper 000 whose motion a sensitivity test alone had called
"quasi-periodic or chaotic": Table I at :math:`\mu\Omega = 0.1` (STA and FOSMC) and Table IV at
:math:`\mu^* = 0.125/\Omega`. Each cell is one :func:`~chatter_gym.orbits.forced_dynamics` run
(largest Lyapunov exponent of the stroboscopic map on two lengths and two step sizes, lock period).

By the exact scaling symmetry of 000's loop (docs/reproduction.md) the three cells of a row with the
same :math:`\mu\Omega` are one dynamical system in the time :math:`t/\mu`: the exponent times
:math:`\mu` must agree across them, which checks the whole computation.

Run: ``python -m studies.orbits.verdicts`` (prints the markdown table of docs/reproduction.md, whose
verdicts ``chatter_gym.reproduce.notes.DYNAMICS`` quotes).
"""

from __future__ import annotations

import math
import sys

from chatter_gym.orbits import forced_dynamics
from chatter_gym.params import Disturbance, FirstOrderSMC, Loop, SuperTwisting

__all__ = ["table_cells", "main"]


def table_cells():
    """(table, row, Omega, loop, controller, disturbance) of the cells judged here."""
    cells = []
    for Om in (1.0, 10.0, 100.0):
        mu = 0.1 / Om
        cells.append(("I", "STA", Om, Loop.second_order_actuator(mu), SuperTwisting(1.5 * math.sqrt(Om), 1.1 * Om)))
        cells.append(("I", "FOSMC", Om, Loop.second_order_actuator(mu), FirstOrderSMC(1.1)))
    for Om in (1.0, 10.0, 100.0):
        mu = 0.125 / Om
        cells.append(("IV", "FOSMC mu*", Om, Loop.second_order_actuator(mu), FirstOrderSMC(1.1)))
        cells.append(("IV", "STA mu*", Om, Loop.second_order_actuator(mu), SuperTwisting(2.127 * math.sqrt(Om),
                                                                                         1.1 * Om)))
    return [(t, r, Om, lp, c, Disturbance(1.0, Om)) for t, r, Om, lp, c in cells]


def main(argv=None) -> int:
    iterations = int((argv or sys.argv[1:] or [400])[0])
    print("| table | cell | Omega | verdict | lambda mu (base) | twice as long | half step | 0-1 test K |")
    print("|---|---|---|---|---|---|---|---|")
    for t, row, Om, loop, ctrl, dist in table_cells():
        r = forced_dynamics(loop, ctrl, dist, iterations=iterations)
        mu = loop.mu
        runs = " | ".join(f"{e.exponent * mu:+.4e} +- {e.error * mu:.1e}" for _, e in r.runs)
        print(f"| {t} | {row} | {Om:g} | {r.verdict} | {runs} | {r.zero_one:.3f} |", flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
