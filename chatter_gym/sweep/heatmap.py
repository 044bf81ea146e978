r"""Heatmap of any table column over two grid axes (``chatter-gym sweep ... --heatmap``).

One panel per (column, facet value): rows of panels are columns, columns of panels the values of
``facet``. Cells are coloured by ``abs(value)`` on a log scale when ``log=True`` (relative errors
spanning decades) and annotated with the signed value; empty cells (no row, or NaN: e.g. HB
predicts no oscillation) are grey. Each (x, y, facet) cell must hold exactly one row: select the
others with ``where`` (``{"controller": "sta"}``) or ``study`` (a name or a list of names).
A spec's ``heatmaps:`` entries are checked with the spec (:func:`check_heatmap_entry`) and drawn by
:func:`heatmaps_from_spec`, which skips (and says so) an entry with no rows yet: a ``--limit`` run.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import sys

import numpy as np

from .schema import SpecError, component_name, describe

__all__ = ["ENTRY_KEYS", "check_heatmap_entry", "heatmap", "heatmap_from_spec", "heatmaps_from_spec"]

#: The keys of a spec's heatmap entry: :func:`heatmap`'s arguments, ``file`` the PNG's name.
ENTRY_KEYS = {"columns", "x", "y", "facet", "where", "study", "log", "title", "file", "annotate"}


def _values(rows, axis: str) -> list:
    vals = []
    for r in rows:
        v = r.get(axis)
        if v not in vals:
            vals.append(v)
    try:
        return sorted(vals)
    except TypeError:
        return vals


def _label(v) -> str:
    if isinstance(v, float):
        return f"{v:.3g}"
    return str(v)


def _grid(rows, column: str, x: str, y: str, xs: list, ys: list) -> np.ndarray:
    Z = np.full((len(ys), len(xs)), np.nan)
    seen = set()
    for r in rows:
        i, j = ys.index(r.get(y)), xs.index(r.get(x))
        if (i, j) in seen:
            raise ValueError(f"heatmap: several rows at {x}={r.get(x)!r}, {y}={r.get(y)!r}; narrow them with "
                             f"where/study or a facet")
        seen.add((i, j))
        v = r.get(column)
        Z[i, j] = np.nan if v is None or isinstance(v, (str, bool)) else float(v)
    return Z


def heatmap(rows: Sequence[Mapping], columns: Sequence[str] | str, x: str, y: str, path: str | Path, *,
            facet: str | None = None, where: Mapping | None = None, study: str | Sequence[str] | None = None, log: bool = True,
            title: str | None = None, annotate: bool = True) -> Path:
    """Draw the heatmaps (module docstring) into ``path`` (PNG) and return it."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    from matplotlib.colors import LogNorm, Normalize

    columns = [columns] if isinstance(columns, str) else list(columns)
    sel = _rows_of(rows, study, where)
    if not sel:
        raise ValueError(f"heatmap: no rows for study={study!r} where={dict(where or {})!r}")
    for a in (x, y) + ((facet,) if facet else ()):
        if all(a not in r for r in sel):
            raise ValueError(f"heatmap: no column {a!r}; columns: {sorted(sel[0])}")
    missing = [c for c in columns if all(c not in r for r in sel)]
    if missing:
        raise ValueError(f"heatmap: no column {missing}; columns: {sorted(sel[0])}")
    xs, ys = _values(sel, x), _values(sel, y)
    fvals = _values(sel, facet) if facet else [None]
    grids = {(c, f): _grid([r for r in sel if facet is None or r.get(facet) == f], c, x, y, xs, ys)
             for c in columns for f in fvals}
    fin = np.concatenate([np.abs(g[np.isfinite(g)]) for g in grids.values()])
    fin = fin[fin > 0] if log else fin
    lo, hi = (float(fin.min()), float(fin.max())) if fin.size else (1e-3, 1.0)
    norm = LogNorm(lo, max(hi, lo * 10)) if log else Normalize(lo, hi if hi > lo else lo + 1)
    w = max(3.2, 0.42 * len(xs) + 1.3)
    h = max(2.4, 0.3 * len(ys) + 1.4)
    fig, axes = plt.subplots(len(columns), len(fvals), squeeze=False, figsize=(w * len(fvals) + 1.2, h * len(columns)),
                             layout="constrained")
    cmap = plt.get_cmap("viridis").with_extremes(bad="0.85")
    im = None
    for a, c in enumerate(columns):
        for b, f in enumerate(fvals):
            ax, Z = axes[a, b], grids[(c, f)]
            shown = np.abs(Z) if log else Z
            im = ax.imshow(np.where(shown > 0, shown, np.nan) if log else shown, origin="lower", aspect="auto",
                           cmap=cmap, norm=norm)
            if annotate and len(xs) * len(ys) <= 400:
                for i, j in zip(*np.nonzero(np.isfinite(Z))):
                    ax.text(j, i, _short(Z[i, j]), ha="center", va="center", fontsize=5.5,
                            color="w" if norm(shown[i, j]) < 0.5 else "k")  # viridis is dark below the middle
            ax.set_xticks(range(len(xs)), [_label(v) for v in xs], rotation=60, fontsize=7)
            ax.set_yticks(range(len(ys)), [_label(v) for v in ys], fontsize=7)
            ax.set_xlabel(x, fontsize=8)
            ax.set_ylabel(y, fontsize=8)
            ax.set_title(c + (f"  ({facet} = {_label(f)})" if facet else ""), fontsize=8)
    fig.colorbar(im, ax=axes, shrink=0.8, label=("|value| (log scale)" if log else "value"))
    if title:
        fig.suptitle(title, fontsize=9)
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(fig)
    return path


def _short(v: float) -> str:
    a = abs(v)
    if a >= 9.95:
        return f"{v:.0f}"
    if a >= 0.0995:
        return f"{v:.2f}"
    return f"{100 * v:.1f}%"


def _names(v, where: str, what: str) -> None:
    if isinstance(v, str):
        return
    if not isinstance(v, list) or not v or not all(isinstance(c, str) for c in v):
        raise SpecError(where, f"expected {what} (text) or a non-empty list of them, got {describe(v)}")


def check_heatmap_entry(entry, where: str = "heatmaps[0]") -> None:
    """Raise :class:`~chatter_gym.sweep.schema.SpecError` unless ``entry`` is a valid ``heatmaps:``
    entry: ``columns`` (a name or list), ``x``, ``y`` (names); optional ``facet`` (a name), ``where``
    (a mapping), ``study`` (a name or list), ``log``/``annotate`` (true/false), ``title`` (text),
    ``file`` (one path component: the PNG is written in the output directory).

    >>> check_heatmap_entry(3, "heatmaps[0]")
    Traceback (most recent call last):
    ...
    chatter_gym.sweep.schema.SpecError: heatmaps[0]: expected a mapping with columns, x, y, got 3 (int)
    """
    if not isinstance(entry, Mapping):
        raise SpecError(where, f"expected a mapping with columns, x, y, got {describe(entry)}")
    bad = sorted(map(str, set(entry) - ENTRY_KEYS))
    missing = sorted({"columns", "x", "y"} - set(entry))
    if bad or missing:
        raise SpecError(where, f"needs columns, x, y (optional {sorted(ENTRY_KEYS - {'columns', 'x', 'y'})}); "
                               f"unknown {bad}, missing {missing}")
    _names(entry["columns"], f"{where}.columns", "a column name")
    for k in ("x", "y", "facet", "title"):
        if entry.get(k) is not None and not isinstance(entry[k], str):
            raise SpecError(f"{where}.{k}", f"expected text, got {describe(entry[k])}")
    for k in ("log", "annotate"):
        if k in entry and not isinstance(entry[k], bool):
            raise SpecError(f"{where}.{k}", f"expected true or false, got {describe(entry[k])}")
    if entry.get("study") is not None:
        _names(entry["study"], f"{where}.study", "a study name")
        for s in [entry["study"]] if isinstance(entry["study"], str) else entry["study"]:
            component_name(s, f"{where}.study")  # the default file name is made of them
    if entry.get("where") is not None and not (isinstance(entry["where"], Mapping)
                                                and all(isinstance(k, str) for k in entry["where"])):
        raise SpecError(f"{where}.where", f"expected a mapping column -> value, got {describe(entry['where'])}")
    if entry.get("file") is not None:
        component_name(entry["file"], f"{where}.file")


def heatmap_from_spec(rows: Sequence[Mapping], entry: Mapping, out_dir: str | Path) -> Path:
    """A ``heatmaps:`` entry of a spec (keys of :func:`heatmap`; ``file`` names the PNG)."""
    check_heatmap_entry(entry, "heatmaps entry")
    e = dict(entry)
    name = e.pop("file", None) or f"heatmap_{_file_part(e.get('study'))}.png"
    return heatmap(rows, e.pop("columns"), e.pop("x"), e.pop("y"), Path(out_dir) / name, **e)


def _file_part(study) -> str:
    if study is None:
        return "all"
    return "_".join([study] if isinstance(study, str) else study)


def _rows_of(rows: Sequence[Mapping], study, where) -> list[Mapping]:
    """The rows of ``study`` (a name, a list of names or None: all) that match every ``where`` item."""
    studies = None if study is None else ([study] if isinstance(study, str) else list(study))
    where = dict(where or {})
    return [r for r in rows if (studies is None or r.get("study") in studies)
            and all(r.get(k) == v for k, v in where.items())]


def _selected(rows: Sequence[Mapping], entry: Mapping) -> bool:
    return bool(_rows_of(rows, entry.get("study"), entry.get("where")))


def heatmaps_from_spec(rows: Sequence[Mapping], entries: Sequence[Mapping], out_dir: str | Path, *,
                       stream=None) -> list[Path]:
    """Draw each of a spec's ``heatmaps:`` entries that has rows (:func:`heatmap_from_spec`); an entry
    whose study has no rows yet (a ``--limit`` run, say) is skipped with a line on ``stream``
    (default stderr) instead of failing. Returns the paths drawn."""
    out = []
    for k, entry in enumerate(entries):
        if not _selected(rows, entry):
            print(f"heatmaps[{k}] ({entry.get('file') or 'study ' + _file_part(entry.get('study'))}): skipped, no rows "
                  "yet (rerun without --limit to complete the table)", file=stream or sys.stderr)
            continue
        out.append(heatmap_from_spec(rows, entry, out_dir))
    return out
