r"""The validation set of settings A and B: where recipes are chosen, never on the held-out grid.

The held-out grid of :func:`agents.compare.heldout_conditions` scores the published study, so a
recipe chosen by its score there would be tuned to it. Recipe changes are chosen here instead.
With the ``"full"`` observation the reward depends on the condition through :math:`\mu\Omega` alone
(README.md beside this module; the same rewards at (0.03, 2), (0.0075, 8), (0.0012, 50)), so a validation set
must differ from the grid in :math:`\mu\Omega`, not merely in (mu, Omega): :data:`VALIDATION_X` is
the geometric midpoint of each pair of neighbouring :math:`\mu\Omega` values of the held-out grid
(24 values from 6.1e-4 to 33, as far from the grid as it allows: 0.02-0.4 decades, the least in
0.09-0.85 where the grid is densest), at (mu, Omega) pairs inside the training ranges with Omega
in {0.7, 7, 200} (:func:`validation_conditions`). The set was fixed before any recipe was scored on it.
Scoring is that of ``chatter-gym compare`` (hybrid
protocol, episode seed 0) without the oracle and ``oracle_table`` (the two rules are the goal's
references), so a run costs a minute or two.

::

    python -m studies.learned_schedules.validation_set RUN_DIR [RUN_DIR ...]   # writes RUN_DIR/validation/compare.json
    python -m studies.learned_schedules.validation_set RUN_DIR ... --pooled     # and the means over the runs (a recipe's seeds)

Each run is scored afresh, never read back from an earlier ``validation/compare.json``: a report
written before a kernel change would compare another simulator's numbers (the study's reports of
6dbc36e predate the near-tangency fix, which moved one of their cells).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np

__all__ = ["VALIDATION_X", "validation_conditions", "validate", "pooled", "main"]



def _midpoints() -> tuple[float, ...]:
    from agents.compare import HELDOUT_MU, HELDOUT_OMEGA

    x = np.unique(np.round([mu * om for mu in HELDOUT_MU for om in HELDOUT_OMEGA], 12))
    return tuple(float(v) for v in np.sqrt(x[1:] * x[:-1]))


#: mu*Omega of the validation conditions: the geometric midpoints of the held-out grid's.
VALIDATION_X = _midpoints()
_KEYS = ("fraction_at_least_mu_star_rule", "fraction_at_least_hb_reward_rule", "fraction_at_least_model_based")


def _omega(x: float) -> float:
    """An Omega off the held-out grid that keeps mu = x / Omega inside [4e-4, 0.25] (the training ranges)."""
    return 0.7 if x < 3.5e-3 else (7.0 if x <= 1.4 else 200.0)


def validation_conditions() -> list[dict]:
    """One condition per :data:`VALIDATION_X` (alpha = 1), in increasing mu*Omega."""
    return [{"set": "validation", "mu": x / _omega(x), "alpha": 1.0, "Omega": _omega(x)} for x in VALIDATION_X]


def validate(run: str | Path, *, out_dir: str | Path | None = None, n_jobs: int = 1) -> dict:
    """``chatter-gym compare`` of ``run`` on :func:`validation_conditions` (no oracle, no table)."""
    from agents.compare import compare

    run = Path(run)
    rep = compare(run, conditions=validation_conditions(), out_dir=out_dir or run / "validation", n_jobs=n_jobs,
                  oracle=False, table=False, plot=False, protocol="hybrid")
    return rep


def summary_line(rep: dict) -> str:
    s = rep["summary"]
    m = s["mean_reward"]
    keys = _KEYS + (("fraction_at_least_hb_identify",) if s.get("fraction_at_least_hb_identify") is not None else ())
    ident = f", hb_identify {m['hb_identify']:.3f}" if "hb_identify" in m else ""
    return (f"{rep['model']}: mean {m['learned']:.3f} (mu* rule {m['mu_star_rule']:.3f}, hb_reward_rule "
            f"{m['hb_reward_rule']:.3f}{ident}); " + ", ".join(f"{k[18:]} {s[k]:.3f}" for k in keys))


#: The figures a recipe is chosen on (README.md beside this module, "How the recipe was chosen"):
#: mean reward per step of the learned schedule and its fractions >= each rule - 0.01.
POOLED_KEYS = ("mean_reward", "fraction_at_least_mu_star_rule", "fraction_at_least_hb_reward_rule")


def pooled(reports: list[dict]) -> dict:
    """Means over ``reports`` (one per seed of a recipe) of :data:`POOLED_KEYS`, and the runs' own
    values: every run weighs the same (each scores the same 24 conditions)."""
    if not reports:
        raise ValueError("reports must hold at least one validation report")
    per = {k: [float(r["summary"][k]["learned"] if k == "mean_reward" else r["summary"][k]) for r in reports]
           for k in POOLED_KEYS}
    return {"runs": len(reports), "mean": {k: float(np.mean(v)) for k, v in per.items()}, "per_run": per}


def pooled_line(p: dict) -> str:
    m = p["mean"]
    return (f"pooled over {p['runs']} runs: mean {m['mean_reward']:.4f}, >= mu* rule - 0.01 on "
            f"{100 * m['fraction_at_least_mu_star_rule']:.1f} %, >= hb_reward_rule - 0.01 on "
            f"{100 * m['fraction_at_least_hb_reward_rule']:.1f} %")


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.learned_schedules.validation_set", description=__doc__.split("\n\n")[0])
    p.add_argument("runs", nargs="+", help="run directories (model.zip + config.yml)")
    p.add_argument("--n-jobs", type=int, default=1)
    p.add_argument("--pooled", action="store_true", help="also print the means over the runs")
    args = p.parse_args(argv)
    reports = []
    for run in args.runs:
        rep = validate(run, n_jobs=args.n_jobs)
        reports.append(rep)
        print(summary_line(rep))
        lost = [(r["mu"] * r["Omega"], r["policies"]["learned"]["reward"] - r["policies"]["mu_star_rule"]["reward"])
                for r in rep["conditions"]
                if r["policies"]["learned"]["reward"] < r["policies"]["mu_star_rule"]["reward"] - 0.01]
        print("  lost to the mu* rule at mu*Omega: " + json.dumps([[round(x, 5), round(d, 3)] for x, d in lost]))
    if args.pooled:
        print(pooled_line(pooled(reports)))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
