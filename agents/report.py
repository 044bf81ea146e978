"""Markdown table and gain plot of a :func:`agents.compare.compare` report."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from chatter_gym.designs import HB_C1, K2_FACTOR

__all__ = ["write_markdown", "plot_gains", "summary_lines", "coefficients", "fosmc_coefficient", "HB_C1", "HB_C2"]

#: HB-optimal constants of 000 (Remarks 2-3): k1 / sqrt(Delta) for amplitude and power, k2 / Delta.
HB_C2 = K2_FACTOR


def _f(x, fmt=".3f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return format(x, fmt)


def _pct(x):
    return None if x is None else 100 * x


def coefficients(rec: Mapping) -> tuple[float, float]:
    """``(k1 / sqrt(Delta), k2 / Delta)`` over the STA steps of a record (NaN if it never used STA).

    Records average the gains over all steps, with k1 = k2 = 0 on FOSMC steps; dividing by the
    STA fraction gives the mean over the STA steps (so a hybrid episode is not shown as low gains).
    """
    f = float(rec.get("sta_fraction", 1.0))
    if not f > 0:
        return math.nan, math.nan
    D = float(rec["Delta"])
    return float(rec["k1"]) / f / math.sqrt(D), float(rec["k2"]) / f / D


def fosmc_coefficient(rec: Mapping) -> float:
    """``M / delta`` over the FOSMC steps of a record (NaN if it never used FOSMC)."""
    f = 1.0 - float(rec.get("sta_fraction", 1.0))
    return float(rec["M"]) / f / float(rec["delta"]) if f > 0 else math.nan


def summary_lines(summary: Mapping) -> list[str]:
    """The headline numbers as plain sentences (also printed by ``chatter-gym demo``)."""
    n = summary.get("n_conditions", 0)
    frac = summary.get("fraction_at_least_hb")
    tol = summary.get("tolerance")
    lines = [f"held-out conditions: {n}"]
    # the two reference rules first (issue 10): 000's mu* rule and the HB design for this reward
    for rule in ("mu_star_rule", "hb_reward_rule", "oracle_table", "hb_identify"):
        f = summary.get(f"fraction_at_least_{rule}")
        if f is None:
            continue
        line = f"learned >= {rule} - {_f(tol, '.2f')} on {_f(_pct(f), '.0f')}% of them"
        if summary.get(f"oracle_share_over_{rule}") is not None:
            line += (f"; captures {_f(summary[f'oracle_share_over_{rule}'], '.2f')} of the oracle's headroom over it "
                     f"(pooled, {summary.get(f'n_oracle_above_{rule}', 0)} conditions)")
        lines.append(line)
    if summary.get("fraction_at_least_model_based") is not None:
        lines.append(f"learned >= per-condition best model-based design - {_f(tol, '.2f')} on "
                     f"{_f(_pct(summary['fraction_at_least_model_based']), '.0f')}% (its mean reward "
                     f"{_f(summary.get('mean_reward_model_based_best'))})")
    lines += [f"learned >= best HB design on {_f(_pct(frac), '.0f')}% of them",
             f"median improvement over best HB: {_f(summary.get('median_improvement_over_hb'))} (reward per step)",
             f"share of the oracle's improvement over HB captured: {_f(summary.get('oracle_share'), '.2f')} "
             f"(pooled; median of per-condition ratios {_f(summary.get('oracle_share_median'), '.2f')}, "
             f"over {summary.get('n_oracle_above_hb', 0)} conditions where the oracle beats HB)"]
    return lines


def write_markdown(report: Mapping, path: str | Path) -> Path:
    """Summary, mean rewards, and per condition the reward, amplitude and power of every policy."""
    rows = report["conditions"]
    names = list(report["summary"]["mean_reward"])
    s = report["summary"]
    md = [f"# Learned schedule vs baselines: `{report['model']}`", "",
          f"Env arguments: `{report['env_kwargs']}`; episode seed {report['seed']}, "
          f"{report['n_episodes']} episode(s) per condition; reward = mean per decision step; scoring protocol "
          f"`{report.get('protocol', 'family')}` (baselines.rollout.PROTOCOLS).", "",
          "## Summary", ""]
    for label, sub in (("all held-out", s), ("inside the training ranges", s.get("in_range", {})),
                       ("outside the training ranges", s.get("beyond", {}))):
        md.append(f"**{label}**: " + "; ".join(summary_lines(sub)) + ".")
        md.append("")
    md += ["| policy | mean reward (all) | inside ranges | outside |", "|---|---|---|---|"]
    for n in names:
        md.append(f"| {n} | {_f(s['mean_reward'][n])} | {_f(s.get('in_range', {}).get('mean_reward', {}).get(n))} "
                  f"| {_f(s.get('beyond', {}).get('mean_reward', {}).get(n))} |")
    for title, key, fmt in (("Reward per step", "reward", ".3f"), ("Amplitude sup|sigma|", "amplitude", ".3g"),
                            ("Power mean (dsigma/dt)^2", "power", ".3g")):
        md += ["", f"## {title}", "", "| set | mu | Omega | " + " | ".join(names) + " |",
               "|---|---|---|" + "---|" * len(names)]
        for r in rows:
            cells = [_f(r["policies"][n].get(key), fmt) for n in names]
            if key == "reward":  # mark the best policy of the row
                vals = [r["policies"][n]["reward"] for n in names]
                b = max(range(len(vals)), key=lambda i: vals[i])
                cells[b] = f"**{cells[b]}**"
            md.append(f"| {r['set']} | {r['mu']:g} | {r['Omega']:g} | " + " | ".join(cells) + " |")
    md += ["", "## Learned gains", "", "Mean over the STA steps (k1, k2) and the FOSMC steps (M); STA fraction "
           "= share of decision steps on STA.", "",
           "| mu | Omega | Omega mu | STA fraction | k1/sqrt(Delta) | k2/Delta | M/delta | oracle STA fraction "
           "| oracle k1/sqrt(Delta) | oracle k2/Delta | oracle M/delta |", "|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in rows:
        cells = []
        for name in ("learned", "oracle"):
            rec = r["policies"].get(name)
            if rec is None:
                cells += ["n/a"] * 4
                continue
            c1, c2 = coefficients(rec)
            cells += [_f(rec.get("sta_fraction"), ".2f"), _f(c1), _f(c2), _f(fosmc_coefficient(rec))]
        md.append(f"| {r['mu']:g} | {r['Omega']:g} | {r['mu'] * r['Omega']:.3g} | " + " | ".join(cells) + " |")
    if "plot" in report.get("files", {}):
        md += ["", f"![learned gains]({Path(report['files']['plot']).name})"]
    p = Path(path)
    p.write_text("\n".join(md) + "\n")
    return p


def plot_gains(rows: Sequence[Mapping], path: str | Path) -> Path:
    """k1/sqrt(Delta) and k2/Delta of the learned schedule (and the oracle) against mu and Omega."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, axes = plt.subplots(2, 2, figsize=(10, 7), sharey="row")
    mus = sorted({r["mu"] for r in rows})
    Oms = sorted({r["Omega"] for r in rows})
    cmap = plt.get_cmap("viridis")
    for col, (xkey, group_key, groups) in enumerate((("mu", "Omega", Oms), ("Omega", "mu", mus))):
        for gi, g in enumerate(groups):
            sel = sorted((r for r in rows if r[group_key] == g), key=lambda r: r[xkey])
            x = [r[xkey] for r in sel]
            color = cmap(gi / max(1, len(groups) - 1))
            learned = [coefficients(r["policies"]["learned"]) for r in sel]
            for row in range(2):
                axes[row, col].plot(x, [c[row] for c in learned], "o-", color=color, label=f"{group_key}={g:g}")
                if all("oracle" in r["policies"] for r in sel):
                    oracle = [coefficients(r["policies"]["oracle"]) for r in sel]
                    axes[row, col].plot(x, [c[row] for c in oracle], "x", color=color, ms=7)
        for row in range(2):
            ax = axes[row, col]
            ax.set_xscale("log")
            ax.set_xlabel(xkey)
            if row == 0:
                ax.axhline(HB_C1["amplitude"], color="k", ls="--", lw=1, label="HB amplitude 2.127")
                ax.axhline(HB_C1["power"], color="k", ls=":", lw=1, label="HB power 1.504")
            else:
                ax.axhline(HB_C2, color="k", ls="--", lw=1, label="HB k2 = 1.1 Delta")
            ax.legend(fontsize=7)
    axes[0, 0].set_ylabel("k1 / sqrt(Delta)")
    axes[1, 0].set_ylabel("k2 / Delta")
    fig.suptitle("Learned STA gains (o, lines) and oracle (x) beside the HB-optimal constants\n"
                 "(gaps: FOSMC chosen at that condition)", fontsize=10)
    fig.tight_layout()
    p = Path(path)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p
