"""``chatter-gym sweep SPEC.yml``: run (or resume) a sweep, then draw its heatmaps."""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

__all__ = ["add_sweep_parser", "run_sweep_command"]


def add_sweep_parser(subparsers) -> argparse.ArgumentParser:
    from .options import add_execution_args

    p = subparsers.add_parser("sweep", help="a grid of loops x controllers x simulate/hb/oracle into a resumable table",
                              description="Compute every point of SPEC.yml not yet in OUT/results.jsonl (rerun the "
                                          "same command after an interruption: only missing tasks run), writing "
                                          "OUT/results.{csv,json} as tasks finish and the spec's heatmaps at the end. "
                                          "Spec format: chatter_gym/sweep/spec.py; docs/scale-out.md.")
    p.add_argument("spec", help="the sweep specification (YAML)")
    p.add_argument("--out", default=None, metavar="DIR", help="results directory (default runs/sweep/<spec name>)")
    p.add_argument("--limit", type=int, default=None, metavar="N", help="compute at most N missing tasks")
    p.add_argument("--heatmap", nargs=3, action="append", default=[], metavar=("COLUMN", "X", "Y"),
                   help="also draw COLUMN over axes X and Y (repeatable; with --facet/--study)")
    p.add_argument("--facet", default=None, help="one panel per value of this axis (for --heatmap)")
    p.add_argument("--study", default=None, help="only this study's rows (for --heatmap)")
    p.add_argument("--plot-only", action="store_true", help="draw the heatmaps from the existing table, compute nothing")
    p.add_argument("--oracle-cache", default=None, metavar="DIR", help="oracle cache directory")
    p.add_argument("--json", action="store_true", help="print the run summary as JSON")
    add_execution_args(p, n_jobs_default=2)
    p.set_defaults(func=run_sweep_command)
    return p


def _default_out(name) -> Path:
    """``runs/sweep/<name>``, the default ``--out``, for a spec ``name`` that is one plain path
    component; any other name (``../x``, ``/abs``, ``a/b``) would let the spec decide where its
    tables are written, so it needs an explicit ``--out``. (The spec's schema refuses such names
    already; this keeps the CLI safe whatever the spec module accepts.)

    >>> _default_out("hb-trust").as_posix()
    'runs/sweep/hb-trust'
    >>> _default_out("../../x")  # doctest: +ELLIPSIS
    Traceback (most recent call last):
    ...
    chatter_gym.cli.errors.InputError: the spec's name '../../x' is not one plain path component: ...
    """
    from .errors import InputError

    text = str(name)
    if (not text.strip() or text in (".", "..") or Path(text).is_absolute() or Path(text).name != text
            or any(c in text for c in "/\\:") or any(ord(c) < 32 for c in text)):
        raise InputError(f"the spec's name {text!r} is not one plain path component: it cannot name the default "
                         "output directory runs/sweep/<name>; give --out DIR")
    return Path("runs") / "sweep" / text


def _check_sweep_args(args, spec) -> Path:
    """Every option and output checked before any task (results are written as tasks finish);
    the output directory."""
    from .errors import InputError
    from .options import check_execution_args, check_matplotlib, check_writable_dir

    if not args.plot_only:
        check_execution_args(args)
    if args.limit is not None and args.limit < 0:
        raise InputError(f"--limit must be an integer >= 0, got {args.limit}")
    out = Path(args.out) if args.out is not None else _default_out(spec.name)
    check_writable_dir("--out", out)
    check_writable_dir("--oracle-cache", args.oracle_cache)
    if args.plot_only and not (out / "results.jsonl").is_file():
        raise InputError(f"--plot-only: {out} holds no results.jsonl yet; run the sweep first (without --plot-only)")
    if spec.heatmaps or args.heatmap:
        check_matplotlib("the heatmaps (the spec's heatmaps or --heatmap)")
    return out


def run_sweep_command(args: argparse.Namespace) -> int:
    from ..sweep.heatmap import heatmap, heatmaps_from_spec
    from ..sweep.runner import run_sweep
    from ..sweep.spec import load_spec
    from ..sweep.store import read_log, table_rows, write_table

    spec = load_spec(args.spec)  # a SpecError (ValueError) names the file, the key path and the value
    out = _check_sweep_args(args, spec)
    if args.plot_only:
        summary = {"n_tasks": len(spec.tasks), "paths": {k: str(v) for k, v in
                                                          write_table(spec, read_log(out / "results.jsonl"), out).items()}}
    else:
        summary = run_sweep(spec, out, backend=args.backend, n_jobs=args.n_jobs, address=args.address,
                            limit=args.limit, progress=not args.json, oracle_cache=args.oracle_cache)
    rows = table_rows(spec, read_log(out / "results.jsonl"))
    # a --limit run has rows for some studies only: their heatmaps are drawn, the others skipped with a line
    figs = [str(p) for p in heatmaps_from_spec(rows, spec.heatmaps, out)] if rows else []
    for col, x, y in args.heatmap:
        figs.append(str(heatmap(rows, col, x, y, out / f"heatmap_{col}_{x}_{y}.png", facet=args.facet,
                                study=args.study)))
    summary["figures"] = figs
    if args.json:
        json.dump(summary, sys.stdout, indent=1)
        sys.stdout.write("\n")
    else:
        s = summary
        if "n_computed" in s:
            print(f"{s['n_tasks']} tasks: {s['n_done_before']} already done, {s['n_computed']} computed, "
                  f"{s['n_missing']} missing; {s['seconds']:.1f} s", file=sys.stderr)
        print("table:", ", ".join(s["paths"].values()), file=sys.stderr)
        for f in figs:
            print("figure:", f, file=sys.stderr)
    return 0
