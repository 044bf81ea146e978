"""The figures of README.md: ``python -m studies.orbits.figures [OUT_DIR]`` (default studies/orbits).

* ``orbits_mu.png``: branches over mu of 000's loop 1/(s(mu s+1)^2) for FOSMC with hysteresis
  (M = 1, b = 0.01) and STA (k1 = 1.5 sqrt 10, k2 = 11), continued in log10(mu), beside HB's prediction
  (and the exact relay orbit for FOSMC); amplitude and frequency;
* ``orbits_fold.png``: the fold of relay orbits on 1/((s+1)^2 (s^2+0.4s+1)) over the hysteresis b;
* ``orbits_sections.png``: stroboscopic sections of the forced cells of 000 Tables I and IV judged in
  docs/reproduction.md.
"""

from __future__ import annotations

import math
import sys
from pathlib import Path

import numpy as np

from chatter_gym.hb import RelayWithHysteresis, SuperTwistingDF, harmonic_balance, relay_orbits
from chatter_gym.orbits import continuation, forced_dynamics, parameter_family
from chatter_gym.orbits._results import _plt, plot_branch
from chatter_gym.params import Disturbance, FirstOrderSMC, Loop, SuperTwisting

__all__ = ["mu_branches", "main"]

FOSMC_B = FirstOrderSMC(1.0, hysteresis=0.01)
STA = SuperTwisting(1.5 * math.sqrt(10.0), 11.0)
FOLD_LOOP = Loop.from_coefficients([1.0], [1.0, 2.4, 2.8, 2.4, 1.0])


def mu_branches(lo: float = -3.0, hi: float = 0.0):
    """Branches over p = log10(mu) for FOSMC with hysteresis and STA (see the module docstring)."""
    out = {}
    for name, ctrl in (("FOSMC, M = 1, b = 0.01", FOSMC_B), ("STA, k1 = 1.5 sqrt(10), k2 = 11", STA)):
        out[name] = continuation(lambda p, c=ctrl: (Loop.second_order_actuator(10.0 ** p), c), lo, hi,
                                 name="log10 mu", ds=0.1, ds_max=0.3, steps=256)
    return out


def _hb_curve(ctrl, mus):
    amp, w = [], []
    for mu in mus:
        loop = Loop.second_order_actuator(mu)
        df = RelayWithHysteresis(ctrl.M, ctrl.hysteresis) if isinstance(ctrl, FirstOrderSMC) else \
            SuperTwistingDF(ctrl.k1, ctrl.k2, ctrl.rho)
        s = harmonic_balance(loop, df).predicted()
        amp.append(s.amplitude if s else np.nan)
        w.append(s.frequency if s else np.nan)
    return np.array(amp), np.array(w)


def figure_mu(path: Path) -> None:
    plt = _plt()
    fig, axes = plt.subplots(2, 2, figsize=(11, 7.5))
    mus = np.logspace(-3, 0, 61)
    for j, (name, br) in enumerate(mu_branches().items()):
        ctrl = FOSMC_B if j == 0 else STA
        mu = 10.0 ** br.parameter
        for i, q in enumerate(("amplitude", "frequency")):
            ax = axes[i, j]
            y = getattr(br, q)
            for k in range(len(mu) - 1):
                ax.loglog(mu[k:k + 2], y[k:k + 2], "-" if br.stable[k] else "--", color="C0", lw=2,
                          label="exact orbit (shooting; dashed: unstable)" if k == 0 else None)
            a, w = _hb_curve(ctrl, mus)
            ax.loglog(mus, a if q == "amplitude" else w, ":", color="C1", lw=2, label="HB (describing function)")
            if j == 0:
                ex = [relay_orbits(Loop.second_order_actuator(m), 1.0, 0.01).predicted() for m in mus[::4]]
                ax.loglog(mus[::4], [getattr(s, q) for s in ex], "k+", label="exact relay orbit (closed form)")
            ax.set_xlabel("mu")
            ax.set_ylabel(q + (" sup|sigma|" if q == "amplitude" else " (rad/s)"))
            ax.set_title(name)
            ax.legend(fontsize=8)
    fig.suptitle("Chattering orbits of 1/(s (mu s + 1)^2): continuation over mu beside harmonic balance")
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def figure_fold(path: Path) -> None:
    plt = _plt()
    fam, b0 = parameter_family(FOLD_LOOP, FirstOrderSMC(1.0, hysteresis=1.2), "hysteresis")
    br = continuation(fam, b0, 1.6, name="hysteresis b", ds=0.1, max_points=40, steps=256)
    fig, ax = plt.subplots(figsize=(6.5, 4.5))
    plot_branch(br, ax, label="exact orbits (dashed: unstable)", color="C0")
    bs = np.linspace(1.2, 1.6, 81)
    hb = [[s.amplitude for s in harmonic_balance(FOLD_LOOP, RelayWithHysteresis(1.0, b)).solutions] for b in bs]
    for b, amps in zip(bs, hb):
        ax.plot([b] * len(amps), amps, ".", color="C1", ms=3)
    ax.plot([], [], ".", color="C1", label="HB solutions")
    f = br.bifurcations[0] if br.bifurcations else None
    ax.set_title("fold of relay orbits, W = 1/((s+1)^2 (s^2+0.4s+1))" + (f"\nfold at b = {f.parameter:.9f}" if f else ""))
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def figure_sections(path: Path, iterations: int = 400) -> None:
    plt = _plt()
    cases = [("000 Table I STA, mu = 0.1, Omega = 1", Loop.second_order_actuator(0.1), SuperTwisting(1.5, 1.1)),
             ("000 Table IV FOSMC, mu* = 0.125, Omega = 1", Loop.second_order_actuator(0.125), FirstOrderSMC(1.1)),
             ("000 Table IV STA, mu* = 0.125, Omega = 1", Loop.second_order_actuator(0.125), SuperTwisting(2.127, 1.1))]
    fig, axes = plt.subplots(1, 3, figsize=(14, 4.2))
    for ax, (title, loop, ctrl) in zip(axes, cases):
        r = forced_dynamics(loop, ctrl, Disturbance(1.0, 1.0), iterations=iterations)
        r.plot(ax)
        ax.set_title(f"{title}\n{r.verdict}, lambda = {r.exponent:.3g} +- {r.error:.1g} 1/s", fontsize=9)
    fig.tight_layout()
    fig.savefig(path, dpi=110)


def main(argv=None) -> int:
    out = Path((argv or sys.argv[1:] or ["studies/orbits"])[0])
    out.mkdir(parents=True, exist_ok=True)
    figure_mu(out / "orbits_mu.png")
    figure_fold(out / "orbits_fold.png")
    figure_sections(out / "orbits_sections.png")
    print(f"wrote {out}/orbits_mu.png, orbits_fold.png, orbits_sections.png")
    return 0


if __name__ == "__main__":
    sys.exit(main())
