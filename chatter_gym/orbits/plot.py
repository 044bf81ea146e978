"""Figures of :mod:`chatter_gym.orbits` (needs the ``plot`` extra: matplotlib)."""

from __future__ import annotations

import numpy as np

__all__ = ["plot_orbit", "plot_branch", "plot_section"]


def _plt():
    try:
        import matplotlib.pyplot as plt
    except ImportError as e:  # pragma: no cover - the extra is missing
        raise ImportError("plotting needs matplotlib: pip install 'chatter-gym[plot]'") from e
    return plt


def plot_orbit(o, axes=None):
    """Left: the orbit in the phase plane (sigma, dsigma/dt); right: the multipliers and the unit circle."""
    plt = _plt()
    if axes is None:
        _, axes = plt.subplots(1, 2, figsize=(9, 4))
    a0, a1 = axes
    tr = o.trajectory
    if tr is not None:
        s = np.append(tr["sigma"], tr["sigma"][:1])
        t = np.append(tr["t"], tr["t"][-1] + (tr["t"][1] - tr["t"][0]))
        a0.plot(s, np.gradient(s, t), lw=1.2)
    a0.set_xlabel(r"$\sigma$")
    a0.set_ylabel(r"$\dot\sigma$")
    a0.set_title(f"T = {o.period:.6g}, sup|sigma| = {o.amplitude:.4g}")
    th = np.linspace(0, 2 * np.pi, 361)
    a1.plot(np.cos(th), np.sin(th), "k-", lw=0.8)
    m = np.array(o.multipliers, dtype=complex)
    a1.plot(m.real, m.imag, "o", color="C0" if o.stable else "C3")
    a1.set_aspect("equal")
    a1.set_xlabel("Re")
    a1.set_ylabel("Im")
    a1.set_title("Floquet multipliers (" + ("stable" if o.stable else "unstable") + ")")
    return axes


def plot_branch(b, ax=None, quantity: str = "amplitude", label: str | None = None, color=None):
    """``quantity`` along the branch: stable solid, unstable dashed; special points marked."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(6, 4))
    y = getattr(b, quantity)
    st = b.stable
    line = None
    for k in range(len(y) - 1):
        line, = ax.plot(b.parameter[k:k + 2], y[k:k + 2], "-" if st[k] and st[k + 1] else "--",
                        color=color or (line.get_color() if line is not None else None),
                        label=label if k == 0 else None)
    marks = {"fold": "s", "period-doubling": "^", "neimark-sacker": "D", "branch-point": "x"}
    for s in b.bifurcations:
        yv = s.amplitude if quantity == "amplitude" else np.interp(s.index - 0.5, np.arange(len(y)), y)
        ax.plot([s.parameter], [yv], marks.get(s.kind, "o"), color="k", label=s.kind)
    ax.set_xlabel(b.name)
    ax.set_ylabel(quantity)
    return ax


def plot_section(f, ax=None):
    """Stroboscopic section of the forced loop: sigma(k T_d) against the second coordinate
    (the STA integrator v if present, else the first actuator state)."""
    plt = _plt()
    if ax is None:
        _, ax = plt.subplots(figsize=(5, 4))
    S = np.asarray(f.section)
    n = f.sigma_index.size
    sig = S[:, :n] @ f.sigma_index
    other = S[:, n] if S.shape[1] - 1 > n else S[:, 0]
    ax.plot(sig, other, ".", ms=2)
    ax.ticklabel_format(useOffset=False)
    for vals, setlim in ((sig, ax.set_xlim), (other, ax.set_ylim)):
        c, spread = float(np.median(vals)), float(np.ptp(vals))
        if spread < 1e-6 * max(abs(c), 1e-300):  # a locked point: show it, not its round-off scatter
            w = 0.05 * max(abs(c), 1e-12)
            setlim(c - w, c + w)
    ax.set_xlabel(r"$\sigma(kT_d)$")
    ax.set_ylabel(r"$v(kT_d)$" if S.shape[1] - 1 > n else r"$x_1(kT_d)$")
    ax.set_title(f"{f.verdict}: lambda = {f.exponent:.3g} +- {f.error:.1g}")
    return ax
