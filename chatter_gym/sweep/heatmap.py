r"""Heatmap of any table column over two grid axes (``chatter-gym sweep ... --heatmap``).

One panel per (column, facet value): rows of panels are columns, columns of panels the values of
``facet``. Cells are coloured by ``abs(value)`` on a log scale when ``log=True`` (relative errors
spanning decades) and annotated with the signed value; empty cells (no row, or NaN: e.g. HB
predicts no oscillation) are grey. Each (x, y, facet) cell must hold exactly one row: select the
others with ``where`` (``{"controller": "sta"}``) or ``study`` (a name or a list of names).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from pathlib import Path

import numpy as np

__all__ = ["heatmap", "heatmap_from_spec"]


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
    studies = None if study is None else ([study] if isinstance(study, str) else list(study))
    sel = [r for r in rows if (studies is None or r.get("study") in studies)
           and all(r.get(k) == v for k, v in dict(where or {}).items())]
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


def heatmap_from_spec(rows: Sequence[Mapping], entry: Mapping, out_dir: str | Path) -> Path:
    """A ``heatmaps:`` entry of a spec (keys of :func:`heatmap`; ``file`` names the PNG)."""
    e = dict(entry)
    allowed = {"columns", "x", "y", "facet", "where", "study", "log", "title", "file", "annotate"}
    bad = sorted(set(e) - allowed)
    if bad or not {"columns", "x", "y"} <= set(e):
        raise ValueError(f"heatmaps: each needs columns, x, y (optional {sorted(allowed - {'columns', 'x', 'y'})}); "
                         f"got {sorted(e)}")
    name = e.pop("file", None) or f"heatmap_{e.get('study') or 'all'}.png"
    return heatmap(rows, e.pop("columns"), e.pop("x"), e.pop("y"), Path(out_dir) / name, **e)
