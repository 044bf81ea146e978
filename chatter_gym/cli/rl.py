"""``chatter-gym train``, ``compare`` and ``demo``: PPO gain scheduling (:mod:`agents`) against the baselines."""

from __future__ import annotations

import argparse
import json
import sys
from collections.abc import Mapping
from pathlib import Path

from ..envs.registration import ENV_ID
from .errors import InputError
from .options import (add_execution_args, check_execution_args, check_matplotlib, check_seed, check_writable_dir,
                      executor_from_args, naming)

__all__ = ["add_train_parser", "add_compare_parser", "add_demo_parser", "preset_names"]


def preset_names() -> list[str]:
    """Every preset defined in ``agents/hyperparams/ppo.yml`` (in any block), sorted."""
    import yaml

    from agents.config import HYPERPARAMS_FILE

    tree = yaml.safe_load(HYPERPARAMS_FILE.read_text())
    return sorted({name for block in tree.values() if isinstance(block, Mapping)
                   for name in (block.get("presets") or {})})


def _add_preset(p: argparse.ArgumentParser, what: str) -> None:
    names = preset_names()
    p.add_argument("--preset", default="quick", choices=names, metavar="NAME",
                   help=f"{what}, a preset of agents/hyperparams/ppo.yml: {', '.join(names)} (default: %(default)s)")


def _train_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--env", default=ENV_ID, help="Gymnasium env id (default: %(default)s)")
    _add_preset(p, "training configuration")
    p.add_argument("--timesteps", type=int, default=None, help="environment steps (default: the preset's)")
    p.add_argument("--seed", type=int, default=None, help="PPO and env seed (default: 0)")
    p.add_argument("--seeds", type=int, nargs="+", default=None, metavar="SEED",
                   help="train one run per seed as parallel tasks (--backend), into OUT/seed_<s>/")
    p.add_argument("--n-envs", type=int, default=None, help="parallel sub-envs (default: the preset's)")
    p.add_argument("--out", default="runs/ppo", help="output directory (default: %(default)s)")
    p.add_argument("--env-kwargs", nargs="*", default=[], metavar="KEY:VALUE",
                   help="env arguments, values parsed as YAML, e.g. c2_range:[1.1,8] w_power:0.5")
    p.add_argument("--hyperparams", nargs="*", default=[], metavar="KEY:VALUE",
                   help="config overrides, values parsed as YAML, e.g. learning_rate:3e-4 "
                   "policy_kwargs.net_arch:[32,32]")
    p.add_argument("--eval-freq", type=int, default=None, help="env steps between evaluations on the pinned "
                   "held-out conditions (0: off; default: the preset's)")
    p.add_argument("--tensorboard", action="store_true", help="log to OUT/tb (needs tensorboard)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")
    p.add_argument("--resume", default=None, metavar="PATH",
                   help="continue a run: a checkpoint .zip, or a run directory (its newest complete checkpoint); "
                   "the run's config.yml is kept, only --timesteps may change it")
    p.add_argument("--overwrite", action="store_true", help="replace the run in a non-empty --out")
    p.add_argument("--verbose", type=int, default=0, help="SB3 verbosity (default: %(default)s)")
    add_execution_args(p, n_jobs_default=2)


def _train_kwargs(args) -> dict:
    from agents.config import parse_overrides

    return dict(env_id=args.env, preset=args.preset, timesteps=args.timesteps, seed=args.seed or 0, n_envs=args.n_envs,
                out_dir=args.out, env_kwargs=parse_overrides(args.env_kwargs, "--env-kwargs"),
                hyperparams=parse_overrides(args.hyperparams, "--hyperparams"), eval_freq=args.eval_freq,
                tensorboard=args.tensorboard, progress_bar=not args.no_progress, resume_from=args.resume,
                overwrite=args.overwrite, verbose=args.verbose)


def _check_train_outputs(args) -> None:
    """Before any work: the seeds, an existing ``--resume``, a writable ``--out`` (each seed's run goes below it)."""
    check_seed("--seed", args.seed)
    check_execution_args(args)
    for s in args.seeds or ():
        check_seed("--seeds", s)
    if args.resume is not None and not Path(args.resume).exists():
        raise InputError(f"--resume: {args.resume}: no such checkpoint or run directory")
    check_writable_dir("--out", args.out)


def _run_train(args) -> int:
    kw = _train_kwargs(args)  # --hyperparams/--env-kwargs parsed, outputs checked, before the heavy imports
    _check_train_outputs(args)
    if args.seeds is not None and (args.seed is not None or args.resume is not None):
        raise InputError("--seeds trains several runs: do not combine it with --seed or --resume")
    from agents.training import resolve_config, train

    if args.resume is None:  # the merged configuration checked now (a resumed run keeps its own config.yml)
        resolve_config(kw["env_id"], preset=kw["preset"], timesteps=kw["timesteps"], seed=kw["seed"],
                       n_envs=kw["n_envs"], env_kwargs=kw["env_kwargs"], hyperparams=kw["hyperparams"],
                       eval_freq=kw["eval_freq"])

    command = args.command_line
    if args.seeds is None:
        path = train(**kw, command=command)
        print(f"saved {path}", file=sys.stderr)
        return 0
    from agents.multiseed import train_seeds

    for key in ("seed", "out_dir", "progress_bar"):
        kw.pop(key)
    with executor_from_args(args) as ex:
        paths = train_seeds(args.seeds, out_dir=args.out, executor=ex, command=command, **kw)
    for path in paths:
        print(f"saved {path}", file=sys.stderr)
    return 0


def add_train_parser(subparsers) -> argparse.ArgumentParser:
    """``chatter-gym train``."""
    p = subparsers.add_parser("train", help="train a PPO gain schedule",
                              description=f"Train PPO gain scheduling on an env id (default {ENV_ID}); saves "
                                          "model.zip, config.yml, args.yml and command.txt in --out.")
    _train_arguments(p)
    p.set_defaults(func=_run_train)
    return p


def _compare_arguments(p: argparse.ArgumentParser, table: bool) -> None:
    add_execution_args(p, n_jobs_default=2)
    p.add_argument("--seed", type=int, default=None,
                   help="first episode seed of the evaluation (default: the scoring's, 0 under legacy)")
    p.add_argument("--n-episodes", type=int, default=None,
                   help="episodes per condition (default: the scoring's, 1 under legacy, 32 under paired)")
    p.add_argument("--scoring", choices=("legacy", "paired"), default="legacy",
                   help="legacy: one episode, the oracle searched on it (the published reports); paired: K "
                        "episodes a cell on the same seeds for every policy, per-cell verdicts with bootstrap "
                        "CIs, the oracle searched on other seeds (agents.verdicts; default: %(default)s)")
    p.add_argument("--no-oracle", action="store_true", help="leave the simulation oracle out (fast)")
    p.add_argument("--cache-dir", default=None, help="oracle cache (default: $CHATTER_GYM_ORACLE_CACHE or runs/oracle_cache)")
    p.add_argument("--table", action=argparse.BooleanOptionalAction, default=table,
                   help="include oracle_table, the oracle's table over 16 training conditions (16 more oracle "
                        "searches, cached; ignored with --no-oracle; default: %(default)s)")
    p.add_argument("--no-plot", action="store_true", help="no gains.png")
    p.add_argument("--protocol", choices=("hybrid", "family"), default="hybrid",
                   help="where a one-family design is scored: in the hybrid env after the same warm-up as the learned "
                        "schedule (default) or in its family's env")
    p.add_argument("--json", action="store_true", help="print the report as JSON")


def _check_compare_args(args, model_dirs, outs) -> None:
    """Before any work: the seed, the execution options, each ``--model`` a run directory, every output writable."""
    if args.seed is not None:
        check_seed("--seed", args.seed)
    check_execution_args(args)
    if args.n_episodes is not None and args.n_episodes < 1:
        raise ValueError(f"--n-episodes must be >= 1, got {args.n_episodes}")
    from agents.verdicts import scoring_settings

    with naming("--scoring " + args.scoring):  # its episodes must not meet a reference's search episodes
        scoring_settings(args.scoring, args.n_episodes, args.seed)
    from agents.rundir import load_run_config

    for d in model_dirs:
        p = Path(d)
        if not p.is_dir():
            raise InputError(f"--model: {p} is not a directory" + ("" if p.exists() else " (no such directory)")
                             + "; give a training run directory (with model.zip and config.yml)")
        load_run_config(p)  # its config.yml: missing, not YAML, not a run's, each named
    for out in outs:
        check_writable_dir("--out", out)
    check_writable_dir("--cache-dir", None if args.no_oracle else args.cache_dir)
    if not args.no_plot:
        check_matplotlib("gains.png (--no-plot to skip it)")


def _compare(args, model_dir, out, executor=None) -> dict:
    from agents.compare import compare

    ex = executor or executor_from_args(args)
    try:
        return compare(model_dir, seed=args.seed, out_dir=out, n_episodes=args.n_episodes, oracle=not args.no_oracle,
                       cache_dir=args.cache_dir, plot=not args.no_plot, progress=not args.json, executor=ex,
                       table=args.table and not args.no_oracle, protocol=args.protocol, scoring=args.scoring)
    finally:
        if executor is None:
            ex.close()


def _print_report(report: dict, as_json: bool) -> None:
    from agents.report import summary_lines

    if as_json:
        print(json.dumps(report, indent=1, default=float))
        return
    s = report["summary"]
    print("\n".join(summary_lines(s)))  # leads with the two reference rules
    print("mean reward per step over held-out conditions:")
    for name, v in s["mean_reward"].items():
        print(f"  {name:18s} {v:+.3f}")
    print("report:", ", ".join(report["files"].values()))


def _run_compare(args) -> int:
    single = len(args.model) == 1
    outs = ([args.out or Path(args.model[0]) / "compare"] if single else
            [Path(m) / "compare" for m in args.model] + [args.out or _common_parent(args.model) / "compare_seeds"])
    _check_compare_args(args, args.model, outs)
    if single:
        _print_report(_compare(args, args.model[0], args.out), args.json)
        return 0
    from agents.aggregate import aggregate_reports, write_aggregate

    with executor_from_args(args) as ex:  # one executor: workers and the oracle memo serve every model
        reports = [_compare(args, m, None, executor=ex) for m in args.model]
    agg = aggregate_reports(reports)
    out = args.out or str(_common_parent(args.model) / "compare_seeds")
    agg["files"] = {k: str(v) for k, v in write_aggregate(agg, out).items()}
    if args.json:
        print(json.dumps(agg, indent=1, default=float))
    else:
        print(agg["markdown"])
        print("report:", ", ".join(agg["files"].values()))
    return 0


def _common_parent(paths):
    parts = [Path(p).resolve().parts for p in paths]
    common = [a for a, *rest in zip(*parts) if all(a == b for b in rest)]
    return Path(*common) if common else Path(".")


def add_compare_parser(subparsers) -> argparse.ArgumentParser:
    """``chatter-gym compare --model DIR``."""
    p = subparsers.add_parser("compare", help="learned schedule vs every baseline on held-out conditions",
                              description="Evaluate a trained model against the baselines on held-out conditions "
                              "(a grid between and beyond the training ranges); writes compare.md, compare.json, "
                              "gains.png.")
    p.add_argument("--model", required=True, nargs="+", metavar="DIR",
                   help="training output directory (with model.zip, config.yml); several (e.g. OUT/seed_*): each "
                        "is compared, then mean and 95%% CI over them (stratified bootstrap, rliable)")
    p.add_argument("--out", default=None, help="report directory (default: MODEL/compare; several models: their "
                   "common parent/compare_seeds)")
    _compare_arguments(p, table=True)
    p.set_defaults(func=_run_compare)
    return p


def _run_demo(args) -> int:
    out = args.out
    _check_compare_args(args, [], [out, Path(out) / "compare"])  # before the training: it takes minutes
    from agents.training import train

    # progress notes on stderr, so that --json leaves stdout parseable
    seed = 0 if args.seed is None else args.seed  # training's seed; the comparison's is the scoring's (0: legacy)
    print(f"[demo] training PPO, preset {args.preset!r}, seed {seed} -> {out}", file=sys.stderr)
    train(preset=args.preset, seed=seed, out_dir=out, progress_bar=not args.json,
          command=args.command_line)
    print("[demo] comparing with the baselines on held-out conditions", file=sys.stderr)
    _print_report(_compare(args, out, None), args.json)
    return 0


def add_demo_parser(subparsers) -> argparse.ArgumentParser:
    """``chatter-gym demo``: quick training, then the comparison table and plot."""
    p = subparsers.add_parser("demo", help="the main job: quick PPO training + comparison with the baselines",
                              description="Train PPO (--preset, default quick), then compare it with every baseline on "
                              "held-out conditions; prints the table and writes the report and gain plot.")
    p.add_argument("--out", default="runs/demo", help="output directory (default: %(default)s)")
    _add_preset(p, "training configuration")
    # the demo stays short on a cold oracle cache: oracle_table (16 more searches) on request
    _compare_arguments(p, table=False)
    p.set_defaults(func=_run_demo)
    return p
