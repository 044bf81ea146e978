"""The Nyquist figure of a harmonic-balance result (extra ``plot``; matplotlib is imported lazily):
:func:`nyquist_plot` draws W(jw) with the -1/N curves and the solutions marked (Fig. 4 of both
papers); :meth:`HarmonicBalanceResult.plot` calls it and returns the matplotlib ``Figure``.
Paper 000's design sweeps are drawn by the study ``studies/paper000_figures``.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["nyquist_plot", "figure_axes"]


def figure_axes(ax, nrows: int = 1, figsize=(6.0, 4.5)):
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
    fig, ax = figure_axes(ax)
    W = result.W  # a TransferFunction: solver and relay orbit store it so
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
