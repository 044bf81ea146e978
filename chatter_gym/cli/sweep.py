"""``chatter-gym sweep SPEC.yml``: run (or resume) a sweep, then draw its heatmaps."""

from __future__ import annotations

import argparse
import json
import sys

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


def run_sweep_command(args: argparse.Namespace) -> int:
    from pathlib import Path

    from ..sweep.heatmap import heatmap, heatmap_from_spec
    from ..sweep.runner import run_sweep
    from ..sweep.spec import load_spec
    from ..sweep.store import read_log, table_rows, write_table
    from .options import check_execution_args

    spec = load_spec(args.spec)
    out = Path(args.out or Path("runs") / "sweep" / spec.name)
    if args.plot_only:
        summary = {"n_tasks": len(spec.tasks), "paths": {k: str(v) for k, v in
                                                          write_table(spec, read_log(out / "results.jsonl"), out).items()}}
    else:
        check_execution_args(args)
        summary = run_sweep(spec, out, backend=args.backend, n_jobs=args.n_jobs, address=args.address,
                            limit=args.limit, progress=not args.json, oracle_cache=args.oracle_cache)
    rows = table_rows(spec, read_log(out / "results.jsonl"))
    figs = [str(heatmap_from_spec(rows, h, out)) for h in spec.heatmaps] if rows else []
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
