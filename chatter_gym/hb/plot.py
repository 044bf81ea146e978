"""Figures of the harmonic-balance analysis (extra ``plot``; matplotlib is imported lazily).

* :func:`nyquist_plot` - W(jw) with the -1/N curves and the solutions marked (Fig. 4 of both papers);
* :func:`k1_sweep_plot` - normalised amplitude A/mu^2 and power P/mu^2 against k1 (000 Fig. 2);
* :func:`mu_sweep_plot` - A, w, P against mu for FOSMC and STA with mu* marked (000 Figs. 3, 5).

Each returns the matplotlib ``Figure``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["nyquist_plot", "k1_sweep_plot", "mu_sweep_plot"]


def _axes(ax, nrows: int = 1, figsize=(6.0, 4.5)):
    import matplotlib.pyplot as plt

    if ax is not None:
        return ax.figure, ax
    fig, axs = plt.subplots(nrows, 1, figsize=figsize, squeeze=True)
    return fig, axs


def nyquist_plot(result, ax=None, n: int = 2000, amplitude_span: float = 1e3):
    """Nyquist plot of ``result.W`` with -1/N and the periodic solutions of a :class:`HarmonicBalanceResult`.

    The -1/N curve is drawn against amplitude; for a frequency-dependent DF (STA) one curve is drawn
    at each solution's frequency (as Fig. 4 of paper 002).
    """
    from .hb.solver import as_transfer_function

    fig, ax = _axes(ax)
    W = as_transfer_function(result.W)
    sols = result.solutions
    ws = [s.frequency for s in sols] or [1.0]
    w = np.geomspace(min(ws) * 1e-2, max(ws) * 1e2, n)
    Wj = W(1j * w)
    ax.plot(Wj.real, Wj.imag, "b-", label="W(jw)")
    df = result.nonlinearity
    A0 = [s.amplitude for s in sols] or [1.0]
    lo = max(min(A0) / math.sqrt(amplitude_span), getattr(df, "min_amplitude", 0.0) * (1 + 1e-9) or 0.0)
    A = np.geomspace(max(lo, 1e-300), max(A0) * math.sqrt(amplitude_span), n)
    for wk in (ws if getattr(df, "frequency_dependent", False) else ws[:1]):
        m = -1.0 / df(A, wk)
        ax.plot(m.real, m.imag, "r--", label=f"-1/N (w = {wk:.4g})" if df.frequency_dependent else "-1/N(A)")
    for s in sols:
        p = complex(W(1j * s.frequency))
        ax.plot(p.real, p.imag, "ko" if s.stable else "kx", ms=8)
        ax.annotate(f"A={s.amplitude:.3g}, w={s.frequency:.4g}", (p.real, p.imag), textcoords="offset points",
                    xytext=(6, 6))
    if sols:  # zoom to the intersections: the interesting part is tiny for a fast actuator
        r = 4 * max(abs(complex(W(1j * s.frequency))) for s in sols)
        ax.set_xlim(-r, r / 2)
        ax.set_ylim(-r, r / 2)
    ax.axhline(0, color="0.7", lw=0.5)
    ax.axvline(0, color="0.7", lw=0.5)
    ax.set_xlabel("Re")
    ax.set_ylabel("Im")
    ax.set_title(result.reason or "harmonic balance")
    ax.legend(loc="best", fontsize="small")
    return fig


def k1_sweep_plot(k2: float = 1.1, k1=None, constant: str = "exact", ax=None):
    """Normalised A/mu^2 (000 eq. 19) and P/mu^2 (eq. 22) against k1 at fixed k2, with the minima (eqs. 20, 23)."""
    from .hb.closed_form import sta_closed_form
    from .hb.design import k1_min_amplitude, k1_min_power

    k1 = np.linspace(0.5, 4.0, 400) * math.sqrt(k2) if k1 is None else np.asarray(k1, dtype=float)
    fig, ax = _axes(ax)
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

    from .hb.closed_form import fosmc_closed_form, sta_closed_form
    from .hb.design import design_sta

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
