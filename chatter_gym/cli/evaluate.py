"""``chatter-gym evaluate``: score baselines and saved models (:mod:`baselines`) on pinned conditions."""

from __future__ import annotations

import argparse
import json
import sys
import time
import zipfile
from pathlib import Path

from ..validation import jsonable
from ._lazy import lazy_attributes, this_module
from .catalog import BASELINE_NAMES
from .errors import InputError
from .options import (add_execution_args, check_execution_args, check_matplotlib, check_seed,
                      check_writable_dir)

__all__ = ["add_evaluate_parser", "run_evaluate", "model_file"]

#: The :mod:`baselines` functions this command runs, imported on first use (numba and scipy: not for
#: ``--help``); called as ``this_module(__name__).name``, so a monkeypatch of this module is seen.
__getattr__ = lazy_attributes(__name__, {
    **dict.fromkeys(("default_conditions", "evaluate_policies", "quick_conditions"), "baselines.evaluate"),
    "make_baselines": "baselines.registry", "reward_table": "baselines.report", "write_report": "baselines.report",
    "SavedModelPolicy": "baselines.saved"})

CONDITION_SETS = ("default", "quick")


def add_evaluate_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("evaluate", help="score baselines and saved SB3 models on pinned conditions",
                              description="Every policy on every condition from the same seeds and initial states; "
                                          "writes evaluation.{md,csv,json,png} to --out. The oracle is searched on "
                                          "the evaluation's seeds and cached (runs/oracle_cache/ or "
                                          "$CHATTER_GYM_ORACLE_CACHE); a cold cache costs ~1 min on 2 cores.")
    p.add_argument("--policies", nargs="+", default=None, metavar="NAME",
                   help=f"baselines to score: {', '.join(BASELINE_NAMES)} or 'all' (default all, or none when "
                        f"--model is given)")
    p.add_argument("--model", action="append", default=[], metavar="PATH",
                   help="a saved SB3 model (.zip, or a training run directory: its model.zip; family and "
                        "observation inferred from its spaces); repeatable")
    p.add_argument("--algo", default="PPO", help="SB3 algorithm class of --model (default PPO)")
    p.add_argument("--conditions", choices=CONDITION_SETS, default="default",
                   help="default: 000's 3x3 grid plus a mu sweep at Omega=10 (19); quick: 3 (default default)")
    p.add_argument("--n-episodes", type=int, default=1, help="episodes per policy and condition (default 1)")
    p.add_argument("--seed", type=int, default=0,
                   help="episode e uses seed SEED+e for every policy (an integer >= 0; default 0)")
    p.add_argument("--observation", choices=("full", "measured"), default="full",
                   help="observation mode of the env (default full; saved models use their own)")
    p.add_argument("--oracle-cache", default=None, metavar="DIR", help="oracle cache directory")
    p.add_argument("--out", default="runs/evaluate", metavar="DIR", help="report directory (default runs/evaluate)")
    p.add_argument("--no-plot", action="store_true", help="skip evaluation.png")
    p.add_argument("--json", action="store_true", help='print {"records": [...], "report": {...}} as JSON')
    add_execution_args(p, n_jobs_default=2)
    p.set_defaults(func=run_evaluate)
    return p


def model_file(path) -> Path:
    """The saved model of ``--model PATH``: the file itself, or a run directory's ``model.zip``.

    Checked here, before any work: a missing path, a directory without ``model.zip`` and a file
    that is not a zip archive (what SB3's ``model.save`` writes) are refused by name."""
    p = Path(path)
    if p.is_dir():
        if not (p / "model.zip").is_file():
            raise InputError(f"--model: {p} is a directory without model.zip (give a saved model's .zip or a "
                             "training run directory)")
        p = p / "model.zip"
    elif not p.exists() and p.with_suffix(".zip").is_file():
        p = p.with_suffix(".zip")  # SB3's own convention: save("m") writes m.zip
    if not p.is_file():
        raise InputError(f"--model: {p}: no such file")
    if not zipfile.is_zipfile(p):
        raise InputError(f"--model: {p} is not a saved model (not a zip archive, as SB3's model.save writes)")
    return p


def _load_saved(policy, path) -> None:
    """Load ``--model PATH`` now (its family and observation are needed to plan the episodes): a
    file that SB3 cannot load (a zip of something else, a torn or foreign ``policy.pth``) is the
    user's input, refused by name before any work, with the loader's own reason."""
    import stable_baselines3

    if not isinstance(getattr(stable_baselines3, policy.algo, None), type):
        raise InputError(f"--algo: stable_baselines3 has no algorithm {policy.algo!r}")
    try:
        policy.controller, policy.observation  # noqa: B018 (each loads the model once)
    except Exception as e:  # the loader's errors on a foreign file: JSON, pickle, torch, zipfile, KeyError, ...
        reason = (str(e).splitlines() or ["no message"])[0]
        reason = reason if len(reason) <= 160 else reason[:157] + "..."
        raise InputError(f"--model {path}: SB3 cannot load it as a saved {policy.algo} model "
                         f"({type(e).__name__}: {reason})") from e


def _policies(args) -> dict:
    names = args.policies
    if names is None:
        names = [] if args.model else ["all"]
    names = [n for item in names for n in item.split(",") if n]
    if "all" in names:
        names = list(BASELINE_NAMES)
    bad = [n for n in names if n not in BASELINE_NAMES]
    if bad:
        raise ValueError(f"--policies: unknown {bad}; choose from {list(BASELINE_NAMES)} or 'all'")
    lib = this_module(__name__)
    env_kwargs = {"observation": args.observation}
    base = lib.make_baselines(env_kwargs, oracle="oracle" in names, cache_dir=args.oracle_cache)
    pols: dict = {n: base[n] for n in names}
    for path in args.model:
        m = lib.SavedModelPolicy(model_file(path), algo=args.algo)
        _load_saved(m, path)
        pols[m.name if m.name not in pols else str(path)] = m
    if not pols:
        raise ValueError("--policies/--model: nothing to evaluate")
    return pols


def run_evaluate(args: argparse.Namespace) -> int:
    check_execution_args(args)
    for name in ("n_episodes", "n_jobs"):
        if getattr(args, name) < 1:
            raise ValueError(f"--{name.replace('_', '-')} must be >= 1, got {getattr(args, name)}")
    check_seed("--seed", args.seed)
    for path in args.model:  # every input and output is checked before any work
        model_file(path)
    for flag, value in (("--out", args.out), ("--oracle-cache", args.oracle_cache)):
        check_writable_dir(flag, value)
    if not args.no_plot:
        check_matplotlib("evaluation.png (--no-plot to skip it)")
    lib = this_module(__name__)
    pols = _policies(args)
    conds = lib.default_conditions() if args.conditions == "default" else lib.quick_conditions()
    t0 = time.perf_counter()
    records = lib.evaluate_policies(pols, conds, env_kwargs={"observation": args.observation},
                                    n_episodes=args.n_episodes, seed=args.seed, n_jobs=args.n_jobs,
                                    progress=not args.json, backend=args.backend, address=args.address)
    seconds = time.perf_counter() - t0
    paths = lib.write_report(records, args.out, plot=not args.no_plot)
    report = {"paths": {k: str(v) for k, v in paths.items()}, "seconds": round(seconds, 2),
              "n_conditions": len(conds), "policies": list(pols), "seed": args.seed, "n_episodes": args.n_episodes}
    if args.json:
        json.dump(jsonable({"records": records, "report": report}), sys.stdout, indent=2, allow_nan=False)
        sys.stdout.write("\n")
        return 0
    print(lib.reward_table(records))
    print(f"\n{len(records)} records ({len(pols)} policies x {len(conds)} conditions) in {seconds:.1f} s; "
          f"report: {', '.join(str(p) for p in paths.values())}")
    return 0

