"""How far one ulp moves a held-out cell: a constant baseline scored with the action map's coefficients
shifted by a few ulps (README.md beside this module, "Across machines").

Another CPU can give the action map's ``exp`` another last bit (:mod:`agents.provenance`); this probe
makes that change on one machine, so that its effect on a cell is measured apart from the kernel's
own. It scores ``--policy`` (a constant baseline of :func:`baselines.policies.constant_baselines`) at
one condition of the held-out grid, under the env arguments of a report, with every coefficient
``c1, c2, m`` of :meth:`chatter_gym.envs.spaces.ActionMap.coefficients` moved by each of ``--shifts``
ulps (``numpy.nextafter``), and prints the gains, the return and the measured frequency of each::

    python -m studies.learned_schedules.ulp_probe [--report models/study/A/seed_0/compare/compare.json] [--condition 0]
        [--policy sta_classical] [--shifts -1 0 1]
"""

from __future__ import annotations

import argparse
import json
from contextlib import contextmanager
from pathlib import Path

import numpy as np

__all__ = ["shifted_coefficients", "probe", "main"]


@contextmanager
def shifted_coefficients(ulps: int):
    """Inside, the action map's coefficients are ``ulps`` ulps above (below, if negative) their value."""
    from chatter_gym.envs import spaces

    original = spaces._to_coef

    def shifted(a, rng):
        c = original(a, rng)
        for _ in range(abs(ulps)):
            c = np.nextafter(c, np.inf if ulps > 0 else 0.0)
        return c

    spaces._to_coef = shifted
    try:
        yield
    finally:
        spaces._to_coef = original


def probe(report: dict, condition: int, policy: str, shifts) -> list[dict]:
    """One record of :func:`baselines.evaluate_policies` per shift (its ``ulps`` added)."""
    from agents.compare import heldout_conditions
    from baselines.evaluate import evaluate_policies
    from baselines.policies import constant_baselines

    kw = dict(report["env_kwargs"])
    cond = heldout_conditions()[condition]
    out = []
    for ulps in shifts:
        with shifted_coefficients(int(ulps)):
            rec = evaluate_policies({policy: constant_baselines(kw)[policy]}, [cond], env_kwargs=kw,
                                    protocol=report.get("protocol", "family"), seed=report.get("seed", 0))[0]
        out.append({"ulps": int(ulps), **rec})
    return out


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.learned_schedules.ulp_probe", description=__doc__.split("\n\n")[0])
    p.add_argument("--report", type=Path, default=Path("models/study/A/seed_0/compare/compare.json"))
    p.add_argument("--condition", type=int, default=0, help="index in agents.compare.heldout_conditions()")
    p.add_argument("--policy", default="sta_classical")
    p.add_argument("--shifts", type=int, nargs="+", default=[-1, 0, 1])
    args = p.parse_args(argv)
    for r in probe(json.loads(args.report.read_text()), args.condition, args.policy, args.shifts):
        gains = ", ".join(f"{k} {r[k]!r}" for k in ("k1", "k2", "M") if k in r and np.isfinite(r[k]) and r[k] != 0)
        print(f"{r['ulps']:+d} ulp: {gains}; return {r['return']:.4f}, frequency {r['frequency']:.1f}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
