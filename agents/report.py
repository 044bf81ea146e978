"""Markdown table and gain plot of a :func:`agents.compare.compare` report."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from pathlib import Path

from chatter_gym.designs import HB_C1, K2_FACTOR

__all__ = ["write_markdown", "plot_gains", "summary_lines", "EXPLANATION"]

#: HB-optimal constants of 000 (Remarks 2-3): k1 / sqrt(Delta) for amplitude and power, k2 / Delta.
HB_C2 = K2_FACTOR


def _f(x, fmt=".3f") -> str:
    if x is None or (isinstance(x, float) and not math.isfinite(x)):
        return "n/a"
    return format(x, fmt)


def _blank(x, fmt=".3f") -> str:
    """A gain of a family never chosen (NaN) as an empty cell, not "n/a"."""
    return "" if isinstance(x, float) and math.isnan(x) else _f(x, fmt)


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


#: What each reference of the summary is, in a few words (for a reader who has not read the README).
REFERENCE_TEXT = {
    "mu_star_rule": "paper 000's rule: FOSMC above mu*, else the HB amplitude-optimal STA",
    "hb_reward_rule": "the same kind of switch, designed from the HB model for this reward",
    "oracle_table": "the oracle's gains on 16 training conditions, interpolated",
    "hb_identify": "the HB reward rule at the mu it identifies from the measurements",
}

#: The two terms of the summary a newcomer cannot guess, in plain words.
EXPLANATION = ("The oracle is the best constant gains (STA or FOSMC) for each condition, found by searching "
               "simulations of that condition; its headroom over a reference is the oracle's reward minus the "
               "reference's. 'Closes x of the gap' means the learned schedule gains the fraction x of that "
               "headroom (1: as good as the oracle, 0: no better than the reference, below 0: worse).")
#: What the held-out conditions are.
HELDOUT_TEXT = ("actuator time constant mu and disturbance frequency Omega that training never drew; the score is "
                "the env's reward per step, higher is better")


def summary_lines(summary: Mapping, *, explain: bool = True) -> list[str]:
    """The headline numbers as plain sentences (printed by ``chatter-gym demo`` and ``compare``).

    ``explain`` says what the conditions are (:data:`HELDOUT_TEXT`) and ends with
    :data:`EXPLANATION` (what the oracle and its headroom are); lines whose figure is missing (no
    oracle run, a reference absent) are left out.
    """
    n = summary.get("n_conditions", 0)
    tol = _f(summary.get("tolerance"), ".2f")
    lines = [f"{n} held-out condition{'' if n == 1 else 's'}" + (f" ({HELDOUT_TEXT})" if explain else "")]

    def gap(share, n_above, what):
        return (f"; closes {_f(share, '.2f')} of the gap from {what} to the oracle (pooled over the {n_above} "
                f"condition{'' if n_above == 1 else 's'} where the oracle beats it)")

    # the two reference rules first: 000's mu* rule and the HB design for this reward
    for rule in ("mu_star_rule", "hb_reward_rule", "oracle_table", "hb_identify"):
        f = summary.get(f"fraction_at_least_{rule}")
        if f is None:
            continue
        line = (f"vs {rule} ({REFERENCE_TEXT[rule]}): the learned schedule is at least as good (within {tol}) "
                f"on {_f(_pct(f), '.0f')}% of them")
        if summary.get(f"oracle_share_over_{rule}") is not None:
            line += gap(summary[f"oracle_share_over_{rule}"], summary.get(f"n_oracle_above_{rule}", 0), "the rule")
        lines.append(line)
    if summary.get("fraction_at_least_model_based") is not None:
        lines.append(f"vs the best model-based design of each condition: at least as good (within {tol}) on "
                     f"{_f(_pct(summary['fraction_at_least_model_based']), '.0f')}% (that design's mean reward "
                     f"{_f(summary.get('mean_reward_model_based_best'))})")
    if summary.get("fraction_at_least_hb") is not None:
        line = (f"vs the best HB design of each condition (amplitude- or power-optimal STA): at least as good on "
                f"{_f(_pct(summary['fraction_at_least_hb']), '.0f')}%, median gain "
                f"{_f(summary.get('median_improvement_over_hb'))} per step")
        if summary.get("oracle_share") is not None:
            line += gap(summary["oracle_share"], summary.get("n_oracle_above_hb", 0), "it")
            line += f"; median of the per-condition shares {_f(summary.get('oracle_share_median'), '.2f')}"
        lines.append(line)
    has_oracle = any(summary.get(k) is not None for k in ("oracle_share", "oracle_share_over_mu_star_rule",
                                                          "oracle_share_over_hb_reward_rule"))
    if explain and has_oracle:
        lines.append(EXPLANATION)
    return lines


def _subsets(s: Mapping) -> list[tuple[str, Mapping]]:
    """The summary's parts worth a paragraph: all held-out conditions, then the conditions inside
    and outside the training ranges where each is neither empty nor all of them."""
    n = s.get("n_conditions", 0)
    out = [("all held-out", s)]
    for label, key in (("inside the training ranges", "in_range"), ("outside the training ranges", "beyond")):
        m = (s.get(key) or {}).get("n_conditions", 0)
        if 0 < m < n:
            out.append((label, s[key]))
        elif m == n > 0:  # one paragraph, which says where they all are
            out[0] = (f"all held-out, every one {label}", s)
    return out


def write_markdown(report: Mapping, path: str | Path) -> Path:
    """Summary, mean rewards, and per condition the reward, amplitude and power of every policy."""
    rows = report["conditions"]
    names = list(report["summary"]["mean_reward"])
    s = report["summary"]
    md = [f"# Learned schedule vs baselines: `{report['model']}`", "",
          f"Env arguments: `{report['env_kwargs']}`; episode seed {report['seed']}, "
          f"{report['n_episodes']} episode(s) per condition; reward = mean per decision step; scoring protocol "
          f"`{report.get('protocol', 'family')}` (baselines.rollout.PROTOCOLS).", "",
          "## Summary", "", f"Held-out conditions: {HELDOUT_TEXT}.", ""]
    parts = _subsets(s)
    for label, sub in parts:
        md.append(f"**{label}**: " + "; ".join(summary_lines(sub, explain=False)) + ".")
        md.append("")
    if any(sub.get(k) is not None for _, sub in parts for k in ("oracle_share", "oracle_share_over_mu_star_rule")):
        md += [EXPLANATION, ""]
    columns = ["mean reward"] if len(parts) == 1 else ["mean reward (all)"] + [f"({label})" for label, _ in parts[1:]]
    md += ["| policy | " + " | ".join(columns) + " |", "|---|" + "---|" * len(parts)]
    for n in names:
        md.append(f"| {n} | " + " | ".join(_f(sub.get("mean_reward", {}).get(n)) for _, sub in parts) + " |")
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
    who = [n for n in ("learned", "oracle") if any(n in r["policies"] for r in rows)]  # no empty oracle columns
    heads = [f"{'' if n == 'learned' else n + ' '}{h}" for n in who
             for h in ("STA fraction", "k1/sqrt(Delta)", "k2/Delta", "M/delta")]
    md += ["", "## Learned gains", "", "Mean over the STA steps (k1, k2) and the FOSMC steps (M); STA fraction "
           "= share of decision steps on STA; a blank: that family never chosen.", "",
           "| mu | Omega | Omega mu | " + " | ".join(heads) + " |", "|---|---|---|" + "---|" * len(heads)]
    for r in rows:
        cells = []
        for name in who:
            rec = r["policies"].get(name)
            if rec is None:
                cells += ["n/a"] * 4
                continue
            c1, c2 = coefficients(rec)
            cells += [_f(rec.get("sta_fraction"), ".2f")] + [_blank(v) for v in (c1, c2, fosmc_coefficient(rec))]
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
