r"""The learned-schedules study: train, compare and summarise over seeds, one run per seed.

Settings (the env ids and their blocks in ``agents/hyperparams/ppo.yml``, preset ``study`` unless
the setting names another):

* ``A``, known condition: ``ChatteringResidual-v0`` (``"full"`` observation; each action a bounded
  correction of ``hb_reward_rule``, :mod:`chatter_gym.envs.residual`; preset ``study_asymmetric``:
  the critic alone also sees the disturbance's phase, :mod:`agents.asymmetric`), compared on the held-out
  grid with every baseline, ``oracle_table`` and the oracle, every policy scored in the hybrid env
  with the same warm-up (``compare``, protocol ``"hybrid"``) and, for the record, with each rule in
  its family's env (``compare_family``, the per-family protocol).
* ``B``, unknown actuator: ``ChatteringMeasured-v0`` (measured observation, drift on), compared with
  drift (``compare``) and without (``compare_nodrift``) against ``hb_identify``, the rules given the
  true condition and the full-information oracle, under the hybrid protocol as in A, and for the
  record under the family protocol it was first published with (``compare_family``,
  ``compare_nodrift_family``).
* ``B_residual``, unknown actuator with residual actions, setting B's recipe of record:
  ``ChatteringMeasuredResidual-v0`` (as ``B``, each action a bounded correction of
  ``hb_identify``'s design; preset ``study_myopic``, gamma 0.5), compared as ``B`` under the hybrid
  protocol, with and without drift.

Layout: ``ROOT/<setting>/seed_<n>/`` is one training run (``model.zip``, ``config.yml``,
``train_time.txt``) with its comparisons in ``compare*/compare.json``; ``ROOT/<setting>/summary*.json``
the statistics over the seeds found (:func:`agents.aggregate.aggregate_files`). A seed whose model and
comparison exist is skipped, so an interrupted study resumes where it stopped.

::

    python -m studies.learned_schedules.study run --setting A --seeds 0 1 2      # one seed after the other
    python -m studies.learned_schedules.study summary --setting A               # mean and 95 % CI over the seeds found
    python -m studies.learned_schedules.study headline   # the recipes of record in one table (writes nothing)
    python -m studies.learned_schedules.study headline --scoring paired   # the same models, paired verdicts
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["SETTINGS", "HEADLINE", "run_seed", "summarize_setting", "format_summary", "markdown_summary", "headline",
           "main", "DEFAULT_ROOT"]

DEFAULT_ROOT = Path("models") / "study"
#: setting -> env id and the comparisons (directory name -> arguments of agents.compare.compare).
SETTINGS = {"A": {"env_id": "ChatteringResidual-v0", "preset": "study_asymmetric",
                  "compare": {"compare": {"protocol": "hybrid"}, "compare_family": {"protocol": "family"}}},
            "B": {"env_id": "ChatteringMeasured-v0",
                  "compare": {"compare": {"protocol": "hybrid"}, "compare_nodrift": {"drift": 0.0, "protocol": "hybrid"},
                              "compare_family": {"protocol": "family"},
                              "compare_nodrift_family": {"drift": 0.0, "protocol": "family"}}},
            "B_residual": {"env_id": "ChatteringMeasuredResidual-v0", "preset": "study_myopic",
                           "compare": {"compare": {"protocol": "hybrid"},
                                       "compare_nodrift": {"drift": 0.0, "protocol": "hybrid"}}}}


def _setting(name: str) -> dict:
    if name not in SETTINGS:
        raise ValueError(f"setting must be one of {sorted(SETTINGS)}, got {name!r}")
    return SETTINGS[name]


def run_seed(setting: str, seed: int, root: str | Path = DEFAULT_ROOT, *, preset: str | None = None, n_jobs: int = 1,
             timesteps: int | None = None, progress: bool = False) -> Path:
    """Train (unless ``model.zip`` exists) and compare (unless ``compare.json`` exists) one seed."""
    from agents.compare import compare
    from agents.training import train

    spec = _setting(setting)
    preset = preset or spec.get("preset", "study")
    run = Path(root) / setting / f"seed_{int(seed)}"
    if not (run / "model.zip").exists():
        train(spec["env_id"], preset=preset, seed=int(seed), out_dir=run, timesteps=timesteps,
              progress_bar=progress, command=f"python -m studies.learned_schedules.study run --setting {setting} --seeds {seed}")
    for name, kwargs in spec["compare"].items():
        if not (run / name / "compare.json").exists():
            compare(run, out_dir=run / name, n_jobs=n_jobs, progress=progress, **kwargs)
    return run


def summarize_setting(setting: str, root: str | Path = DEFAULT_ROOT, *, reps: int = 2000) -> dict:
    """:func:`agents.aggregate.aggregate_files` of every comparison of the setting over the seeds
    found; written to ``ROOT/<setting>/summary_<comparison>.json``."""
    from agents.aggregate import aggregate_files

    spec = _setting(setting)
    base = Path(root) / setting
    out = {}
    for name in spec["compare"]:
        paths = sorted(base.glob(f"seed_*/{name}/compare.json"))
        if not paths:
            continue
        s = aggregate_files(paths, reps=reps)
        s["train_time"] = {p.parent.parent.name: (p.parent.parent / "train_time.txt").read_text().strip()
                           for p in paths if (p.parent.parent / "train_time.txt").exists()}
        (base / f"summary_{name}.json").write_text(json.dumps({k: v for k, v in s.items() if k != "markdown"},
                                                              indent=1))
        out[name] = s
    return out


def _rows(s: dict):
    for k, v in s["metrics"].items():
        if v["mean"] is not None and v["ci_low"] is not None:
            yield k, v["mean"], v["ci_low"], v["ci_high"], v["per_run"]


def format_summary(s: dict) -> str:
    """The metrics over seeds as plain lines (mean [95 % CI])."""
    lines = [f"{s['n_runs']} seeds x {s['n_conditions']} held-out conditions (95 % stratified-bootstrap CI)"]
    lines += [f"  {k:34s} {m:+.3f} [{lo:+.3f}, {hi:+.3f}]" for k, m, lo, hi, _ in _rows(s)]
    lines.append("  baselines' mean reward: " + ", ".join(f"{n} {v:+.3f}" for n, v in s["baseline_mean_reward"].items()))
    lines.append("  probability of improvement: " + ", ".join(f"{n} {v:.2f}" for n, v in
                                                             s["probability_of_improvement"].items()))
    return "\n".join(lines)


def markdown_summary(s: dict) -> str:
    """The metrics over seeds as a markdown table (mean [95 % CI], per seed)."""
    rows = ["| metric (mean over seeds) | value | 95 % CI | per seed |", "|---|---|---|---|"]
    rows += [f"| `{k}` | {m:.3f} | [{lo:.3f}, {hi:.3f}] | " + ", ".join("-" if v is None else f"{v:.3f}" for v in pr)
             + " |" for k, m, lo, hi, pr in _rows(s)]
    rows += [f"| probability of improvement over `{n}` | {v:.2f} | | |" for n, v in s["probability_of_improvement"].items()]
    rows += ["", "| policy | mean reward |", "|---|---|", f"| learned | {s['metrics']['mean_reward']['mean']:.3f} |"]
    rows += [f"| {n} | {v:.3f} |" for n, v in s["baseline_mean_reward"].items()]
    return "\n".join(rows)


#: The recipes of record: setting -> (its label, its reference rules, in the order the table gives them).
HEADLINE = {"A": ("A, known condition (`ChatteringResidual-v0`)", ("hb_reward_rule", "mu_star_rule")),
            "B_residual": ("B, unknown actuator, drift (`ChatteringMeasuredResidual-v0`)",
                           ("hb_reward_rule", "hb_identify"))}


def headline(root: str | Path = DEFAULT_ROOT, *, reps: int = 2000) -> str:
    """The recipes of record (:data:`HEADLINE`) on the held-out grid, protocol ``"hybrid"``, as one markdown
    table: mean reward per step over the seeds with its 95 % stratified-bootstrap CI, the references' and
    the oracle's mean reward, and the fraction of conditions where the learned schedule is at least as good
    as each reference (``learned >= reference - 0.01``) with its CI. Reads ``compare/compare.json`` of
    every seed found and writes nothing."""
    from agents.aggregate import aggregate_files

    def ci(m, scale=1.0, fmt="{:.3f}"):
        return (fmt.format(scale * m["mean"]) + " [" + fmt.format(scale * m["ci_low"]) + ", "
                + fmt.format(scale * m["ci_high"]) + "]")

    rows = ["| setting (seeds) | learned | references (mean reward) | oracle | learned >= reference - 0.01 |",
            "|---|---|---|---|---|"]
    for setting, (label, refs) in HEADLINE.items():
        paths = sorted((Path(root) / setting).glob("seed_*/compare/compare.json"))
        if not paths:
            raise ValueError(f"no reports under {Path(root) / setting}/seed_*/compare/")
        s = aggregate_files(paths, reps=reps)
        m, base = s["metrics"], s["baseline_mean_reward"]
        names = {"hb_reward_rule": "`hb_reward_rule`", "mu_star_rule": "mu* rule", "hb_identify": "`hb_identify`"}
        rows.append(f"| {label} ({s['n_runs']}) | {ci(m['mean_reward'])} | "
                    + ", ".join(f"{names[r]} {base[r]:.3f}" for r in refs) + f" | {base['oracle']:.3f} | "
                    + "; ".join(f"{names[r]} {ci(m[f'fraction_at_least_{r}'], 100, '{:.1f}')} %" for r in refs) + " |")
    return "\n".join(rows)


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m studies.learned_schedules.study", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="train and compare seeds, one after the other (resumable)")
    r.add_argument("--setting", required=True, choices=sorted(SETTINGS))
    r.add_argument("--seeds", type=int, nargs="+", required=True)
    r.add_argument("--root", default=str(DEFAULT_ROOT))
    r.add_argument("--preset", default=None, help="ppo.yml preset (default: the setting's, else 'study')")
    r.add_argument("--timesteps", type=int, default=None)
    r.add_argument("--n-jobs", type=int, default=1, help="comparison worker processes (default 1)")
    s = sub.add_parser("summary", help="mean and 95 %% CI over the seeds found")
    s.add_argument("--setting", required=True, choices=sorted(SETTINGS))
    s.add_argument("--root", default=str(DEFAULT_ROOT))
    s.add_argument("--reps", type=int, default=2000)
    s.add_argument("--markdown", action="store_true", help="markdown tables (the README's)")
    h = sub.add_parser("headline", help="the recipes of record in one markdown table (reads the reports, writes nothing)")
    h.add_argument("--root", default=str(DEFAULT_ROOT))
    h.add_argument("--reps", type=int, default=2000)
    h.add_argument("--scoring", choices=["legacy", "paired"], default="legacy",
                   help="legacy: the published one-episode reports (compare/); paired: the K-episode verdicts on both "
                        "held-out sets with the ulp probes (paired_*/, studies/learned_schedules/protocol.py)")
    args = p.parse_args(argv)
    if args.cmd == "headline":
        if args.scoring == "paired":
            from .protocol import before_table

            print(before_table(args.root, reps=args.reps))
        else:
            print(headline(args.root, reps=args.reps))
        return 0
    if args.cmd == "run":
        for seed in args.seeds:
            print(f"[study] setting {args.setting}, seed {seed}", file=sys.stderr)
            run_seed(args.setting, seed, args.root, preset=args.preset, n_jobs=args.n_jobs, timesteps=args.timesteps)
        return 0
    from agents.aggregate import physics_note
    from agents.provenance import platform_note

    for name, summ in summarize_setting(args.setting, args.root, reps=args.reps).items():
        print(f"== setting {args.setting}, {name}")
        print(markdown_summary(summ) if args.markdown else format_summary(summ))
        for note in (physics_note(summ.get("physics", {})), platform_note(summ.get("platform", {}))):
            if note:
                print(note, file=sys.stderr)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
