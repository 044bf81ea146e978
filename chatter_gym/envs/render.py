"""Rendering of the last decision interval: sigma(t) and u(t) with the HB amplitude band."""

from __future__ import annotations

import numpy as np

__all__ = ["render_interval"]


def render_interval(record: np.ndarray | None, info: dict, mode: str, state: dict) -> np.ndarray | None:
    """Draw ``record`` (rows [t, sigma, u, ubar]) and return an RGB array (``"rgb_array"``) or
    show the figure (``"human"``). ``state`` keeps the figure between calls."""
    # rgb_array draws on a bare Figure with the Agg canvas: no pyplot, no GUI backend needed
    from matplotlib.figure import Figure

    if "fig" not in state:
        if mode == "human":
            import matplotlib.pyplot as plt

            state["fig"] = plt.figure(figsize=(6, 4), dpi=100)
        else:
            state["fig"] = Figure(figsize=(6, 4), dpi=100)
    fig = state["fig"]
    fig.clear()
    ax1, ax2 = fig.subplots(2, 1, sharex=True)
    if record is not None:
        rec = record[np.isfinite(record[:, 0])]
        t, sig, u = rec[:, 0], rec[:, 1], rec[:, 2]
        ax1.plot(t, sig, lw=0.8, color="C0", label=r"$\sigma$")
        ax2.plot(t, u, lw=0.8, color="C1", label="u")
        A = float(info.get("A_ref", np.nan))
        if np.isfinite(A) and t.size:
            ax1.axhspan(-A, A, color="C2", alpha=0.2, label="HB-optimal amplitude")
    fam = "STA" if info.get("sta", True) else "FOSMC"
    ax1.set_title(f"{fam}  mu={info.get('mu', np.nan):.3g}  alpha={info.get('alpha', np.nan):.3g}  "
                  f"Omega={info.get('Omega', np.nan):.3g}", fontsize=9)
    ax1.set_ylabel(r"$\sigma$")
    ax2.set_ylabel("u")
    ax2.set_xlabel("t [s]")
    ax1.legend(loc="upper right", fontsize=7)
    fig.tight_layout()
    if mode == "human":
        import matplotlib.pyplot as plt

        plt.pause(0.001)
        return None
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return np.asarray(canvas.buffer_rgba())[..., :3].copy()
