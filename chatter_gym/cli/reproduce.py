"""``chatter-gym reproduce``: both papers' tables beside our HB and simulated values."""

from __future__ import annotations

import argparse
import difflib
import time

from ._lazy import lazy_attributes, this_module
from .catalog import PAPER_TABLES, PAPERS
from .options import add_execution_args, executor_from_args, print_json

__all__ = ["add_reproduce_parser", "run_reproduce"]

#: ``evaluate`` and ``registry`` come from :mod:`chatter_gym.reproduce` on first use (numba and scipy:
#: not for ``--help``).
__getattr__ = lazy_attributes(__name__, dict.fromkeys(("evaluate", "registry"), "chatter_gym.reproduce"))


def add_reproduce_parser(subparsers) -> argparse.ArgumentParser:
    p = subparsers.add_parser("reproduce", help="regenerate the tables of papers 000 and 002 beside the printed values",
                              description="Every printed cell: published value, our HB value, our simulated value, "
                                          "relative difference and status (reproduced / differs, with evidence).")
    p.add_argument("--paper", default=None, metavar="PAPER",
                   help=f"000 or 002 (or a full name: {', '.join(PAPERS.values())}); default both")
    p.add_argument("--table", action="append", default=None, metavar="TABLE",
                   help=f"only this table, repeatable: {_table_list()}")
    p.add_argument("--json", action="store_true", help='print {"cells": [...]} as JSON')
    add_execution_args(p, n_jobs_default=1)
    p.set_defaults(func=run_reproduce)
    return p


def _tables(paper: str | None) -> list[str]:
    """The tables of ``paper`` (None: both papers), in the registry's order."""
    return list(dict.fromkeys(c.table for c in this_module(__name__).registry(paper)))


def _names(tables) -> str:
    return ", ".join(repr(t) if " " in t else t for t in tables)


def _table_list() -> str:
    return "; ".join(f"paper {k}: {_names(PAPER_TABLES[k])}" for k in PAPERS)


def _cells(paper: str | None, tables: list[str] | None):
    """The registry's cells, or a ``ValueError`` that names the valid tables (and the closest one)."""
    if tables:
        valid = _tables(paper)
        lower = {t.lower(): t for t in valid}
        for t in tables:
            if t.lower() not in lower:
                close = difflib.get_close_matches(t.lower(), list(lower), n=1)
                hint = f"; did you mean {lower[close[0]]!r}?" if close else ""
                raise ValueError(f"--table: no table {t!r} in {'both papers' if paper is None else 'paper ' + paper}; "
                                 f"valid tables: {_names(valid)}{hint}")
    return this_module(__name__).registry(paper, tables)


def _fmt(x) -> str:
    if x is None:
        return "-"
    return x if isinstance(x, str) else f"{x:.6g}"


def run_reproduce(args: argparse.Namespace) -> int:
    cells = _cells(args.paper, args.table)  # a bad --paper/--table: main's one error line
    t0 = time.perf_counter()
    with executor_from_args(args) as ex:
        this_module(__name__).evaluate(cells, ex if args.backend == "ray" or args.n_jobs > 1 else None)
    if args.json:
        print_json({"cells": [c.to_dict() for c in cells]})
        return 0
    head = ("paper", "table", "row", "column", "quantity", "published", "hb", "simulated", "rel_err", "status")
    rows = [(c.paper, c.table, c.row, c.column, c.quantity, _fmt(c.published), _fmt(c.hb_value), _fmt(c.sim_value),
             "-" if c.rel_error is None else f"{c.rel_error:+.2e}", c.status) for c in cells]
    width = [max(len(str(r[i])) for r in rows + [head]) for i in range(len(head))]
    print("  ".join(h.ljust(w) for h, w in zip(head, width)))
    for c, r in zip(cells, rows):
        print("  ".join(str(v).ljust(w) for v, w in zip(r, width)))
        if c.note:
            print("      note: " + c.note)
    n = sum(c.status == "reproduced" for c in cells)
    print(f"\n{n}/{len(cells)} cells reproduced, {len(cells) - n} differ (with notes); {time.perf_counter() - t0:.1f} s")
    return 0
