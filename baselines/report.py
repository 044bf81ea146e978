"""Evaluation reports: markdown, CSV, JSON, and amplitude/power vs mu (000 Figs. 3 and 5)."""

from __future__ import annotations

import csv
import json
import math
from collections.abc import Sequence
from pathlib import Path

import numpy as np

from chatter_gym.designs import HB_AMPLITUDE_C1, HB_C1, HB_POWER_C1, K2_FACTOR, M_FACTOR
from chatter_gym.hb import critical_mu, fosmc_closed_form, sta_closed_form
from chatter_gym.validation import jsonable

__all__ = ["write_report", "reward_table"]

_TABLE_COLS = ("policy", "controller", "mu", "Omega", "reward", "amplitude", "hb_amplitude", "power", "hb_power",
               "frequency", "k1", "k2", "M", "sta_fraction", "diverged")


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.4g}"
    return str(v)


def _conditions(records) -> list[tuple]:
    seen: dict[tuple, None] = {}
    for r in records:
        seen.setdefault((r["mu"], r["alpha"], r["Omega"]), None)
    return list(seen)


def reward_table(records: Sequence[dict]) -> str:
    """Markdown pivot: one row per condition, one column per policy, cells = mean reward per step."""
    pols = list(dict.fromkeys(r["policy"] for r in records))
    cell = {(r["mu"], r["alpha"], r["Omega"], r["policy"]): r["reward"] for r in records}
    lines = ["| mu | alpha | Omega | " + " | ".join(pols) + " |", "|" + "---|" * (3 + len(pols))]
    for mu, al, Om in _conditions(records):
        vals = [cell.get((mu, al, Om, p), math.nan) for p in pols]
        best = np.nanmax(vals) if not all(math.isnan(v) for v in vals) else math.nan
        txt = [f"**{_fmt(v)}**" if v == best else _fmt(v) for v in vals]
        lines.append(f"| {mu:.4g} | {al:.4g} | {Om:.4g} | " + " | ".join(txt) + " |")
    return "\n".join(lines)


def records_table(records: Sequence[dict]) -> str:
    """Markdown table of the main columns of every record."""
    lines = ["| " + " | ".join(_TABLE_COLS) + " |", "|" + "---|" * len(_TABLE_COLS)]
    lines += ["| " + " | ".join(_fmt(r.get(c, "")) for c in _TABLE_COLS) + " |" for r in records]
    return "\n".join(lines)


def _plot(records: Sequence[dict], path: Path) -> Path:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    # the Omega with the most distinct mu values (the default sweep) gives the curves against mu
    by_om: dict[tuple, set] = {}
    for r in records:
        by_om.setdefault((r["alpha"], r["Omega"]), set()).add(r["mu"])
    alpha, Om = max(by_om, key=lambda k: (len(by_om[k]), k[1]))
    rs = [r for r in records if r["alpha"] == alpha and r["Omega"] == Om]
    delta, Delta = alpha, alpha * Om
    mus = np.logspace(math.log10(min(r["mu"] for r in rs)) - 0.2, math.log10(max(r["mu"] for r in rs)) + 0.2, 200)
    fig, axes = plt.subplots(1, 2, figsize=(11, 4.2))
    curves = {f"HB FOSMC M={M_FACTOR} delta": lambda mu: fosmc_closed_form(M_FACTOR * delta, mu),
              f"HB STA {HB_AMPLITUDE_C1} (amplitude)":
                  lambda mu: sta_closed_form(HB_AMPLITUDE_C1 * math.sqrt(Delta), K2_FACTOR * Delta, mu),
              f"HB STA {HB_POWER_C1} (power)":
                  lambda mu: sta_closed_form(HB_POWER_C1 * math.sqrt(Delta), K2_FACTOR * Delta, mu)}
    for ax, q in zip(axes, ("amplitude", "power")):
        for (label, f), ls in zip(curves.items(), ("-", "--", ":")):
            ax.plot(mus, [getattr(f(m), q) for m in mus], "k", ls=ls, lw=1, label=label)
        obj = "amplitude" if q == "amplitude" else "power"
        mstar = critical_mu(M_FACTOR * delta, HB_C1[obj] * math.sqrt(Delta), K2_FACTOR * Delta, obj)
        ax.axvline(mstar, color="0.6", lw=0.8)
        ax.text(mstar, ax.get_ylim()[0], f" mu*={mstar:.3g}", color="0.4", fontsize=8, va="bottom")
        for p in dict.fromkeys(r["policy"] for r in rs):
            pr = sorted((r for r in rs if r["policy"] == p), key=lambda r: r["mu"])
            ax.plot([r["mu"] for r in pr], [r[q] for r in pr], "o", ms=4, label=f"{p} (sim)")
        ax.set(xscale="log", yscale="log", xlabel="mu [s]", ylabel=q,
               title=f"{q} vs mu (delta={delta:g}, Delta={Delta:g})")
        ax.grid(True, which="both", alpha=0.3)
    axes[1].legend(fontsize=7, loc="best")
    fig.tight_layout()
    fig.savefig(path, dpi=120)
    plt.close(fig)
    return path


def write_report(records: Sequence[dict], out_dir, *, plot: bool = True) -> dict[str, Path]:
    """Write ``evaluation.md``, ``evaluation.csv``, ``evaluation.json`` (and ``evaluation.png``)
    into ``out_dir``; returns their paths keyed ``markdown``, ``csv``, ``json``, ``plot``."""
    records = list(records)
    if not records:
        raise ValueError("records must not be empty")
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"markdown": out / "evaluation.md", "csv": out / "evaluation.csv", "json": out / "evaluation.json"}
    md = ["# Evaluation on pinned conditions", "",
          "Mean reward per decision step (best per condition in bold).", "", reward_table(records), "",
          "## All records", "", records_table(records), ""]
    paths["markdown"].write_text("\n".join(md))
    keys = list(dict.fromkeys(k for r in records for k in r))
    with paths["csv"].open("w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=keys)
        w.writeheader()
        w.writerows(records)
    # NaN is not JSON: write null
    paths["json"].write_text(json.dumps({"records": jsonable(records)}, indent=1))
    if plot:
        paths["plot"] = _plot(records, out / "evaluation.png")
    return paths
