"""Figures of paper 000's design sweeps, from the library's closed forms (needs matplotlib):

* :func:`k1_sweep_plot` - normalised amplitude A/mu^2 and power P/mu^2 against k1 (000 Fig. 2);
* :func:`mu_sweep_plot` - A, w, P against mu for FOSMC and STA with mu* marked (000 Figs. 3, 5).

Each returns the matplotlib ``Figure``. ``python -m studies.paper000_figures.sweep_plot [--out DIR]``
writes the three figures of README.md beside this file.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np

from chatter_gym.hb.closed_form import fosmc_closed_form, sta_closed_form
from chatter_gym.hb.design import design_sta, k1_min_amplitude, k1_min_power
from chatter_gym.hb.plot import figure_axes

__all__ = ["k1_sweep_plot", "mu_sweep_plot", "main"]

#: The figures the README shows: file name -> (function, keyword arguments).
FIGURES = {
    "fig2_k1_sweep.png": ("k1_sweep_plot", {}),
    "fig3_mu_sweep_amplitude.png": ("mu_sweep_plot", {"objective": "amplitude"}),
    "fig5_mu_sweep_power.png": ("mu_sweep_plot", {"objective": "power"}),
}


def k1_sweep_plot(k2: float = 1.1, k1=None, constant: str = "exact", ax=None):
    """Normalised A/mu^2 (000 eq. 19) and P/mu^2 (eq. 22) against k1 at fixed k2, with the minima (eqs. 20, 23)."""
    k1 = np.linspace(0.5, 4.0, 400) * math.sqrt(k2) if k1 is None else np.asarray(k1, dtype=float)
    fig, ax = figure_axes(ax)
    cf = [sta_closed_form(k, k2, 1.0, constant) for k in k1]
    ax.plot(k1, [c.amplitude for c in cf], "b-", label="A / mu^2")
    ax.plot(k1, [c.power for c in cf], "r-", label="P / mu^2")
    for f, col in ((k1_min_amplitude, "b"), (k1_min_power, "r")):
        k = f(k2, constant)
        c = sta_closed_form(k, k2, 1.0, constant)
        ax.plot([k], [c.amplitude if col == "b" else c.power], col + "o")
        ax.axvline(k, color=col, ls=":", lw=0.8)
    ax.set_xlabel("k1")
    ax.set_ylabel("normalised value")
    ax.set_title(f"STA, k2 = {k2:g}")
    ax.legend()
    return fig


def mu_sweep_plot(delta: float = 1.0, Delta: float = 1.0, objective: str = "amplitude", mus=None,
                  constant: str = "exact"):
    """A, w and P against mu for FOSMC (M = 1.1 delta) and the STA designed for ``objective``; mu* marked."""
    import matplotlib.pyplot as plt

    mus = np.geomspace(1e-3, 1.0, 200) if mus is None else np.asarray(mus, dtype=float)
    d = design_sta(Delta, None, objective, delta=delta, constant=constant)
    fig, axs = plt.subplots(3, 1, figsize=(6.0, 8.0), sharex=True)
    fo = [fosmc_closed_form(d.fosmc_M, m) for m in mus]
    st = [sta_closed_form(d.k1, d.k2, m, constant) for m in mus]
    for ax, key, label in zip(axs, ("amplitude", "frequency", "power"), ("A", "w", "P")):
        ax.loglog(mus, [getattr(c, key) for c in fo], "b-", label="FOSMC")
        ax.loglog(mus, [getattr(c, key) for c in st], "r-", label="STA")
        ax.axvline(d.mu_star_amplitude if objective == "amplitude" else d.mu_star_power, color="k", ls=":")
        ax.set_ylabel(label)
        ax.legend(fontsize="small")
    axs[-1].set_xlabel("mu")
    axs[0].set_title(f"delta = {delta:g}, Delta = {Delta:g}, STA gains minimising {objective}")
    return fig


def main(argv=None) -> None:
    """Write :data:`FIGURES` into ``--out`` (default: ``figures/`` beside this file)."""
    import matplotlib

    matplotlib.use("Agg")
    parser = argparse.ArgumentParser(prog="python -m studies.paper000_figures.sweep_plot", description=__doc__)
    parser.add_argument("--out", type=Path, default=Path(__file__).resolve().parent / "figures")
    args = parser.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    for name, (function, kwargs) in FIGURES.items():
        fig = globals()[function](**kwargs)
        fig.savefig(args.out / name, dpi=100, bbox_inches="tight")
        print(args.out / name)


if __name__ == "__main__":
    main()
