r"""Cells of the published tables and the statuses given to them.

A :class:`Cell` names one printed number (paper, table, row, column, quantity), the value the paper
prints, which of our values is checked against it (``check="simulated"`` or ``"hb"``), how to get
the HB value (a zero-argument callable) and the simulated value (a :class:`SimSpec` plus the
quantity read from its result). The status is decided only by comparing the computed value with
the printed one (:func:`decide`); ``note`` holds the evidence gathered for cells that differ.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from ..validation import jsonable

__all__ = ["SimSpec", "Cell", "decide", "printed_tolerance", "PAPERS", "paper_key"]

#: Short and full names of the two papers.
PAPERS = {"000": "perez-ventura-fridman-fosmc-vs-sta", "002": "boiko-fridman-2005-continuous-smc"}


def paper_key(name: str) -> str:
    """``"000"``, ``"0"`` or the full file name (with or without ``.txt``) -> ``"000"``/``"002"``."""
    s = str(name).strip().removesuffix(".txt")
    for key, full in PAPERS.items():
        if s in (key, str(int(key)), full) or (len(s) >= 4 and full.startswith(s)):
            return key
    raise ValueError(f"paper must be one of {sorted(PAPERS)} or {sorted(PAPERS.values())}, got {name!r}")


@dataclass(frozen=True)
class SimSpec:
    """One simulation: ``kind="steady"`` runs :func:`~chatter_gym.sim.simulate_batch` (transient
    criterion of that module); ``kind="limsup"`` runs the disturbed loop for ``windows`` measurement
    windows after a warm-up and records sup|sigma| per window (:mod:`.runner`). ``dt_factor``
    scales the default step (the convergence checks use 1/2). ``output`` ``"x1"`` asks for the sup
    of the plant output x1 = sigma/(s+1) of 002 Example 1 instead of sigma. ``t_final`` (steady kind
only) runs exactly [0, t_final] instead (for loops that never reach a steady oscillation)."""

    loop: Any
    controller: Any
    disturbance: Any = None
    kind: str = "steady"
    x0: float = 1.0
    dt_factor: float = 1.0
    output: str = "sigma"
    t_final: float | None = None

    def key(self) -> tuple:
        return (repr(self.loop), repr(self.controller), repr(self.disturbance), self.kind, self.x0,
                self.dt_factor, self.output, self.t_final)


@dataclass
class Cell:
    """One printed number and how we compute it (see the module docstring).

    ``tol`` is the relative tolerance; ``None`` means the printed precision
    (:func:`printed_tolerance`). ``published`` may be a string for non-numeric entries
    ("infinite"); then ``expect`` decides the status from the computed value.
    ``explain`` receives the cell after evaluation and returns extra evidence for the note;
    ``extra_sims`` are further simulations it may use (an alternative reading, dt halved), run in
    the same batches as everything else; their results land in ``extra_results``.
    """

    paper: str
    table: str
    row: str
    column: str
    quantity: str
    published: float | str
    check: str = "simulated"
    hb: Callable[[], float | None] | None = None
    sim: SimSpec | None = None
    tol: float | None = None
    digits: str | None = None
    note: str = ""
    expect: Callable[[Cell], bool] | None = None
    explain: Callable[[Cell], str] | None = None
    extra_sims: dict[str, SimSpec] = field(default_factory=dict)
    extra_results: dict[str, Any] = field(default_factory=dict, init=False, repr=False)
    hb_value: float | None = field(default=None, init=False)
    sim_value: float | None = field(default=None, init=False)
    sim_result: Any = field(default=None, init=False, repr=False)
    rel_error: float | None = field(default=None, init=False)
    status: str = field(default="", init=False)

    def __post_init__(self) -> None:
        if self.check not in ("simulated", "hb"):
            raise ValueError(f"check must be 'simulated' or 'hb', got {self.check!r}")
        if self.check == "simulated" and self.sim is None:
            raise ValueError("sim: a cell checked against simulation needs a SimSpec")
        if self.check == "hb" and self.hb is None:
            raise ValueError("hb: a cell checked against HB needs an hb callable")

    @property
    def checked_value(self) -> float | None:
        return self.sim_value if self.check == "simulated" else self.hb_value

    def to_dict(self) -> dict:
        def num(x):
            return None if x is None else jsonable(float(x))
        return {"paper": self.paper, "table": self.table, "row": self.row, "column": self.column,
                "quantity": self.quantity,
                "published": self.published if isinstance(self.published, str) else num(self.published),
                "hb": num(self.hb_value), "simulated": num(self.sim_value), "rel_error": num(self.rel_error),
                "status": self.status, "note": self.note}


def printed_tolerance(text: str) -> float:
    """Relative half-unit of the last printed digit of ``text`` (e.g. ``"6.314e-3"`` -> 0.5e-3/6.314),
    slightly widened (1e-9) so that an exact tie still counts."""
    mant = text.lower().split("e")[0]
    decimals = len(mant.split(".")[1]) if "." in mant else 0
    return 0.5 * 10.0 ** (-decimals) / abs(float(mant)) + 1e-9


def decide(cell: Cell) -> None:
    """Set ``rel_error`` and ``status`` of an evaluated cell from the computed and printed values."""
    value = cell.checked_value
    if isinstance(cell.published, str):
        ok = cell.expect(cell) if cell.expect is not None else False
        cell.rel_error = None
    elif value is None or not math.isfinite(value):
        ok = False
        cell.rel_error = None
    else:
        cell.rel_error = (value - cell.published) / abs(cell.published)
        tol = cell.tol if cell.tol is not None else printed_tolerance(cell.digits or repr(cell.published))
        ok = abs(cell.rel_error) <= tol
    cell.status = "reproduced" if ok else "differs"
    extra = cell.explain(cell) if cell.explain is not None else ""
    cell.note = "; ".join(s for s in (cell.note, extra) if s)
