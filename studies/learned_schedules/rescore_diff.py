"""Two scorings of the same models, side by side: how far a rescore moved each cell and each summary.

``python -m studies.learned_schedules.rescore_diff OLD_ROOT NEW_ROOT --setting A`` reads ``ROOT/<setting>/seed_*/<comparison>/
compare.json`` under both roots (e.g. ``models/study`` and a copy of its models rescored elsewhere with
``python -m studies.learned_schedules.study run --setting A --seeds 0 1 2 --root NEW_ROOT``) and prints, per comparison:

* the largest difference of a cell's reward per step, for the learned schedule and for any baseline,
  and where it is;
* how many (seed, condition) verdicts "learned >= reference - tolerance" (:data:`agents.rules.TOLERANCE`)
  flip, for each reference rule;
* every summary metric's mean over the seeds (:func:`agents.aggregate.aggregate_files`), old and new.

The two must be the same models on the same conditions (checked). A policy scored in one of them only
(a rescore with ``--no-oracle --no-table``, say) is left out, and so is every summary metric it
enters. README.md beside this module, "On another machine".
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

from agents.aggregate import aggregate_files
from agents.rules import REFERENCE_RULES, TOLERANCE

__all__ = ["cell_differences", "verdict_flips", "summary_differences", "main"]


def _reports(root: Path, setting: str, name: str) -> list[tuple[Path, dict]]:
    paths = sorted((root / setting).glob(f"seed_*/{name}/compare.json"))
    return [(p, json.loads(p.read_text())) for p in paths]


def _pairs(old: list, new: list):
    if [p.parent.parent.name for p, _ in old] != [p.parent.parent.name for p, _ in new]:
        raise ValueError(f"the two roots hold other seeds: {[p.parent.parent.name for p, _ in old]} against "
                         f"{[p.parent.parent.name for p, _ in new]}")
    for (p, a), (_, b) in zip(old, new):
        keys = [(c["mu"], c["Omega"]) for c in a["conditions"]], [(c["mu"], c["Omega"]) for c in b["conditions"]]
        if keys[0] != keys[1]:
            raise ValueError(f"{p}: the two scorings hold other conditions")
        yield p.parent.parent.name, a, b


def cell_differences(pairs) -> dict[str, tuple[float, str]]:
    """``{"learned": (largest |difference|, where), "baselines": (...)}`` of the cells' reward per step."""
    out = {"learned": (0.0, ""), "baselines": (0.0, "")}
    for seed, a, b in pairs:
        for ca, cb in zip(a["conditions"], b["conditions"]):
            for pol, rec in ca["policies"].items():
                if pol not in cb["policies"]:
                    continue
                d = abs(cb["policies"][pol]["reward"] - rec["reward"])
                key = "learned" if pol == "learned" else "baselines"
                if d > out[key][0]:
                    out[key] = (d, f"{seed} mu={ca['mu']:g} Omega={ca['Omega']:g} {pol}")
    return out


def verdict_flips(pairs) -> dict[str, int]:
    """For each reference rule: the (seed, condition) cells whose verdict learned >= rule - TOLERANCE differs."""
    flips = {r: 0 for r in REFERENCE_RULES}
    for _, a, b in pairs:
        for ca, cb in zip(a["conditions"], b["conditions"]):
            for r in REFERENCE_RULES:
                if r not in ca["policies"] or r not in cb["policies"]:
                    continue
                at_least = [c["policies"]["learned"]["reward"] >= c["policies"][r]["reward"] - TOLERANCE
                            for c in (ca, cb)]
                flips[r] += at_least[0] != at_least[1]
    return flips


def summary_differences(old_paths, new_paths) -> dict[str, tuple[float, float]]:
    """Each summary metric's mean over the seeds, where both scorings give it: ``{metric: (old, new)}``."""
    m_old, m_new = aggregate_files(old_paths)["metrics"], aggregate_files(new_paths)["metrics"]
    return {k: (v["mean"], m_new[k]["mean"]) for k, v in m_old.items()
            if v["mean"] is not None and k in m_new and m_new[k]["mean"] is not None}


def main(argv=None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.learned_schedules.rescore_diff", description=__doc__.split("\n\n")[0])
    p.add_argument("old", type=Path)
    p.add_argument("new", type=Path)
    p.add_argument("--setting", required=True)
    args = p.parse_args(argv)
    names = sorted({q.parent.name for q in (args.old / args.setting).glob("seed_*/*/compare.json")})
    for name in names:
        old, new = _reports(args.old, args.setting, name), _reports(args.new, args.setting, name)
        if not new:
            continue
        pairs = list(_pairs(old, new))
        print(f"== setting {args.setting}, {name}: {len(pairs)} seeds x {len(pairs[0][1]['conditions'])} conditions")
        for who, (d, where) in cell_differences(pairs).items():
            print(f"  largest cell difference, {who}: {d:.4f} ({where})")
        print(f"  verdicts flipped (learned >= rule - {TOLERANCE:g}): "
              + ", ".join(f"{r} {n}" for r, n in verdict_flips(pairs).items()))
        try:
            summary = summary_differences([q for q, _ in old], [q for q, _ in new])
        except ValueError as e:  # a probe's reports hold only the verdicts' references, not the HB designs
            print(f"  no summary: {e}")
            continue
        for k, (a, b) in summary.items():
            print(f"  {k:34s} {a:+.3f} -> {b:+.3f} ({b - a:+.3f})")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
