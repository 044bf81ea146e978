r"""dt-halving tables of the kernel, one per controller family: the error and the observed order.

Each case is the paper-000 loop (plant 1/s, actuator 1/(mu s + 1)^2, mu = 0.01) under one
controller, without and with the disturbance sin(10 t), run for 30 chattering periods from sigma = 1
and measured over the last 20. For 16, 32, ..., 1024 steps per period the table gives the error of
sigma at the end and the relative errors of the measured amplitude, frequency and averaged power
against the run at 8192 steps per period, and the order log2(e(h) / e(h/2)) between neighbouring
columns. The env's default is 32 steps per period.

Run from the repository root: ``python -m studies.kernel_convergence.convergence`` (a few seconds
once compiled). The same file runs against another checkout of the library, e.g. the kernel
before a change: ``git worktree add /tmp/old COMMIT && PYTHONPATH=/tmp/old python
studies/kernel_convergence/convergence.py``.
"""

from __future__ import annotations

import argparse
import json
import math

from chatter_gym import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from chatter_gym.sim import LoopBatch

MU = 0.01
#: nominal chattering period of these loops (all chatter near 50 rad/s at mu = 0.01)
PERIOD = 2 * math.pi / 50.0
PERIODS, MEASURED_FROM = 30, 10
STEPS_PER_PERIOD = (16, 32, 64, 128, 256, 512, 1024)
REFERENCE_STEPS = 8192
#: the measured quantities of the table beside sigma(T): (index in run_case's tuple, name)
QUANTITIES = ((1, "amplitude"), (2, "frequency"), (3, "power"))
CONTROLLERS = {
    "FOSMC, ideal relay (M = 1.2)": FirstOrderSMC(1.2),
    "FOSMC, hysteresis b = 1e-3": FirstOrderSMC(1.2, hysteresis=1e-3),
    "STA (k1 = 6.7, k2 = 11), rho = 1/2": SuperTwisting(6.7, 11.0),
    "PFSM (beta = 5), rho = 1/3": PowerFractional(5.0, 1.0 / 3.0),
}


def run_case(controller, alpha: float, steps_per_period: int,
             event_rtol: float | None = None) -> tuple[float, float, float, float]:
    """(sigma at the end, measured amplitude, frequency, averaged power) of one run; ``event_rtol``:
    ``LoopBatch.advance``'s (None: its default, and a checkout that predates it runs too)."""
    batch = LoopBatch(Loop.second_order_actuator(MU), controller, Disturbance(alpha, 10.0),
                      dt=PERIOD / steps_per_period)
    kw = {} if event_rtol is None else {"event_rtol": event_rtol}
    m = batch.advance(PERIODS * PERIOD, measure_from=MEASURED_FROM * PERIOD, **kw)
    return float(batch.sigma[0]), float(m["amplitude"][0]), float(m["frequency"][0]), float(m["power"][0])


def order(errors: list[float]) -> list[float]:
    """log2 of the ratio of neighbouring errors (nan where an error is 0)."""
    return [math.log2(a / b) if a > 0 and b > 0 else math.nan for a, b in zip(errors, errors[1:])]


def table() -> dict:
    rows = {}
    for name, ctrl in CONTROLLERS.items():
        for alpha in (0.0, 1.0):
            ref = run_case(ctrl, alpha, REFERENCE_STEPS)
            runs = [run_case(ctrl, alpha, s) for s in STEPS_PER_PERIOD]
            rows[f"{name}, alpha = {alpha:g}"] = {
                "sigma_error": [abs(r[0] - ref[0]) for r in runs],
                **{f"{q}_rel_error": [abs(r[i] - ref[i]) / abs(ref[i]) for r in runs]
                   for i, q in QUANTITIES},
            }
    return rows


def markdown(rows: dict) -> str:
    head = "| case | quantity | " + " | ".join(str(s) for s in STEPS_PER_PERIOD) + " |"
    lines = [head, "|" + "---|" * (len(STEPS_PER_PERIOD) + 2)]
    for case, r in rows.items():
        for key, label in (("sigma_error", "sigma(T) error"),
                           *((f"{q}_rel_error", f"{q}, rel. error") for _, q in QUANTITIES)):
            e = r[key]
            lines.append(f"| {case} | {label} | " + " | ".join(f"{x:.1e}" for x in e) + " |")
            lines.append("| | order | " + " | ".join(f"{x:.1f}" for x in order(e)) + " | |")
    return "\n".join(lines)


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--json", help="also write the table's numbers to this file")
    args = parser.parse_args(argv)
    rows = table()
    print(markdown(rows))
    if args.json:
        with open(args.json, "w") as fh:
            json.dump({"steps_per_period": STEPS_PER_PERIOD, "rows": rows}, fh, indent=1)


if __name__ == "__main__":
    main()
