r"""The learned schedule beside the rules over :math:`\mu\Omega`, from ``compare.json`` files.

Three panels over :math:`\mu\Omega` (the one quantity the reward depends on with the ``"full"``
observation), one marker per held-out condition and seed: the STA gain :math:`k_1/\sqrt\Delta`
where STA was chosen, the FOSMC gain :math:`M/\delta` where FOSMC was, and the reward relative
to ``hb_reward_rule``. Vertical lines: where the :math:`\mu^*` rule (amplitude, 0.125) and
``hb_reward_rule`` switch from STA to FOSMC.

``python -m agents.schedule_plot OUT.png RUN/compare/compare.json ...``
"""

from __future__ import annotations

import json
import sys
from collections.abc import Sequence
from pathlib import Path

from .report import coefficients, fosmc_coefficient

__all__ = ["plot_schedule", "main"]

_STYLE = {"learned": ("o", "C0"), "mu_star_rule": ("s", "C3"), "hb_reward_rule": ("D", "C2"),
          "oracle_table": ("^", "C1"), "oracle": ("x", "k"), "hb_identify": ("v", "C4")}


def learned_label(n_runs: int) -> str:
    """The legend entry of the learned schedule over ``n_runs`` trained models.

    >>> learned_label(1), learned_label(3)
    ('learned (1 seed)', 'learned (3 seeds)')
    """
    return f"learned ({n_runs} seed{'' if n_runs == 1 else 's'})"


def plot_schedule(paths: Sequence[str | Path], out: str | Path, title: str | None = None) -> Path:
    """Write the figure of the module docstring for the runs' ``compare.json`` files."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from baselines.model_based import HbRewardRulePolicy
    from baselines.policies import MuStarRulePolicy

    reports = [json.loads(Path(p).read_text()) for p in paths]
    kw = {k: v for k, v in reports[0]["env_kwargs"].items() if k not in ("controller", "observation")}
    switches = {"mu* rule (amplitude)": MuStarRulePolicy(env_kwargs=kw).mu_star(1.0, 1.0),
                "hb_reward_rule": HbRewardRulePolicy(env_kwargs=kw).mu_star(1.0, 1.0)}
    fig, axes = plt.subplots(3, 1, figsize=(8, 9), sharex=True)
    names = [n for n in _STYLE if n in reports[0]["conditions"][0]["policies"]]
    for name in names:
        marker, color = _STYLE[name]
        runs = reports if name == "learned" else reports[:1]  # baselines do not depend on the seed
        xs, c1s, ms, dr = [], [], [], []
        for rep in runs:
            for row in rep["conditions"]:
                rec, ref = row["policies"][name], row["policies"]["hb_reward_rule"]
                x = row["mu"] * row["Omega"]
                c1, _ = coefficients(rec)
                xs.append(x)
                c1s.append(c1)
                ms.append(fosmc_coefficient(rec))
                dr.append(rec["reward"] - ref["reward"])
        label = learned_label(len(reports)) if name == "learned" else name
        kwargs = {"marker": marker, "color": color, "ls": "none", "alpha": 0.7 if name == "learned" else 0.9,
                  "mfc": "none" if name != "oracle" else color}
        axes[0].plot(xs, c1s, label=label, **kwargs)
        axes[1].plot(xs, ms, **kwargs)
        axes[2].plot(xs, dr, **kwargs)
    for ax in axes:
        ax.set_xscale("log")
        for (label, v), ls in zip(switches.items(), ("--", ":")):
            ax.axvline(v, color="grey", ls=ls, lw=1, label=f"{label} switches at {v:.3g}" if ax is axes[0] else None)
    axes[2].axhline(0.0, color="C2", lw=0.8)
    axes[2].axhspan(-0.01, 0.01, color="C2", alpha=0.15, lw=0)
    axes[0].set_ylabel("k1 / sqrt(Delta) (STA chosen)")
    axes[1].set_ylabel("M / delta (FOSMC chosen)")
    axes[2].set_ylabel("reward - hb_reward_rule")
    axes[2].set_yscale("symlog", linthresh=0.1)
    axes[2].set_xlabel("mu * Omega (= mu Delta / delta)")
    axes[0].legend(fontsize=7, ncol=2)
    fig.suptitle(title or "Learned schedule beside the rules on the held-out grid", fontsize=10)
    fig.tight_layout()
    p = Path(out)
    p.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(p, dpi=110)
    plt.close(fig)
    return p


def main(argv: list[str] | None = None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    if len(argv) < 2:
        print(__doc__.strip().splitlines()[-1], file=sys.stderr)
        return 2
    print(plot_schedule(argv[1:], argv[0]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
