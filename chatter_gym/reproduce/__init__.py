"""Reproduction of both papers' tables (``chatter-gym reproduce``): a registry of printed cells, their
HB and simulated values computed in batches, and a status per cell (docs/reproduction.md)."""

from .cells import PAPERS, Cell, SimSpec, decide, paper_key, printed_tolerance
from .paper000 import cells_000
from .paper002 import cells_002
from .runner import LimsupResult, evaluate, run_limsup, x1_amplitude

__all__ = ["PAPERS", "Cell", "SimSpec", "decide", "paper_key", "printed_tolerance", "cells_000", "cells_002",
           "LimsupResult", "evaluate", "run_limsup", "x1_amplitude", "registry"]


def registry(paper: str | None = None, tables=None) -> list[Cell]:
    """The cells of ``paper`` (``"000"``, ``"002"`` or a full name; None: both), optionally only
    ``tables`` (e.g. ``["II", "text"]``, case-insensitive)."""
    keys = list(PAPERS) if paper is None else [paper_key(paper)]
    cells = [c for k in keys for c in (cells_000() if k == "000" else cells_002())]
    if tables:
        want = {str(t).lower() for t in tables}
        cells = [c for c in cells if c.table.lower() in want]
        if not cells:
            raise ValueError(f"table: no cell in tables {sorted(want)} for paper {paper!r}")
    return cells
