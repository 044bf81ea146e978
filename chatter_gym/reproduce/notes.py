r"""Evidence for cells that differ: the scaling symmetry of paper 000's loop, the spread of sup|sigma|
between windows of a quasi-periodic motion, Table IV's alternative reading and dt halving.

Scaling symmetry (exact for :math:`W = 1/(s(\mu s+1)^2)`, :math:`F = \sin\Omega t`, alpha = 1):
with :math:`t = \mu\tau`, FOSMC (fixed M) gives :math:`\sigma/\mu` and STA with
:math:`k_1 \propto \sqrt{\Omega}`, :math:`k_2 \propto \Omega` gives :math:`\sigma/(\mu^2\Omega)` as functions
of :math:`\mu\Omega` alone. So cells of Tables I and IV with the same :math:`\mu\Omega` are *one*
dynamical system and must print the same normalised amplitude.
"""

from __future__ import annotations

import math

from .printed000 import MUS_I, OMEGAS, TABLE_I

__all__ = ["scaling_note", "table4_alternative", "normalised", "convergence_note"]


def normalised(ctrl: str, mu: float, Omega: float, value: float) -> float:
    """sigma/mu (FOSMC) or sigma/(mu^2 Omega) (STA): a function of mu*Omega only."""
    return value / mu if ctrl == "FOSMC" else value / (mu * mu * Omega)


def _parse(cell) -> tuple[str, float, float]:
    ctrl = cell.row.split()[0]
    Omega = float(cell.column.split("=")[1])
    mu = cell.sim.loop.mu
    return ctrl, mu, Omega


def _window_range(cell) -> str:
    r = cell.sim_result
    return (f"sup|sigma| per window ({r.window:.4g} s, {r.windows} windows after {r.warmup:.4g} s) ranges "
            f"over [{r.window_min:.4g}, {r.amplitude:.4g}]; simulated = the largest")


#: What the motion of the disturbed cells is: largest Lyapunov exponent of the stroboscopic
#: map times mu (one number per scaling-symmetric diagonal; base / twice as long / half step agree, see
#: docs/reproduction.md), from ``python -m studies.orbits.verdicts`` (checked by studies/orbits/test_verdicts.py).
DYNAMICS = {("I", "STA", 0.1): "chaotic: largest Lyapunov exponent x mu = +0.0103 +- 0.0010 (Omega = 1; "
                               "+0.0104, +0.0120 at Omega = 10, 100); 0-1 test K = 0.998",
            ("I", "FOSMC", 0.1): "periodic, locked to the disturbance (period T_d): exponent x mu = -0.04694",
            ("IV", "FOSMC", 0.125): "periodic, locked with period 5 T_d, weakly attracting: exponent x mu = "
                                    "-4.398e-4 +- 1e-8 (contraction time 2270 mu = 45 disturbance periods: a "
                                    "shorter run still sees a transient that looks quasi-periodic)",
            ("IV", "STA", 0.125): "periodic, locked (period T_d): exponent x mu = -0.03417 +- 1e-5"}


def dynamics_note(cell) -> str:
    """The verdict periodic / chaotic of :data:`DYNAMICS` for the cells it covers, else ""."""
    ctrl, mu, Om = _parse(cell)
    for (table, c, muOm), text in DYNAMICS.items():
        if table == cell.table and c == ctrl and math.isclose(mu * Om, muOm, rel_tol=1e-9):
            return f"dynamics: {text}"
    return ""


def scaling_note(cell) -> str:
    """Table I: the printed cells sharing this cell's mu*Omega, normalised, beside ours."""
    if cell.status == "reproduced":
        return dynamics_note(cell)
    ctrl, mu, Om = _parse(cell)
    group = [(m, O, float(TABLE_I[(ctrl, m)][j])) for m in MUS_I for j, O in enumerate(OMEGAS)
             if math.isclose(m * O, mu * Om, rel_tol=1e-9)]
    parts = [_window_range(cell)]
    r = cell.sim_result
    inside = r.window_min <= cell.published <= r.amplitude
    parts.append("the printed value lies inside that range (a shorter run reports less)" if inside else
                 "the printed value lies outside that range")
    if len(group) > 1:
        printed = ", ".join(f"{normalised(ctrl, m, O, v):.4g} (mu={m:g},Omega={O:g})" for m, O, v in group)
        parts.append(f"same mu*Omega = {mu * Om:g} (exact scaling symmetry, one dynamical system): printed "
                     f"normalised amplitudes {printed} disagree inside the paper, ours "
                     f"{normalised(ctrl, mu, Om, cell.sim_value):.5g}")
    if "half_dt" in cell.extra_results:
        h = cell.extra_results["half_dt"]
        parts.append(f"dt halved: {h.amplitude:.5g} (rel change {h.amplitude / cell.sim_value - 1:.1e})")
    parts.append(dynamics_note(cell))
    return "; ".join(p for p in parts if p)


#: Table IV readings that reproduce the printed rows: mu_1 = 0.5/Omega (twice eq. 33's 0.25) and
#: mu_2 ~ 1/(14 Omega) (found by a sweep; both FOSMC and STA rows independently point to
#: mu*Omega in [0.0713, 0.0717], not eq. 33's 0.0833).
TABLE_IV_ALT = {"mu_1": 0.5, "mu_2": 1.0 / 14.0}


def table4_alternative(cell) -> str:
    """Table IV: evidence from the alternative reading of rows mu_1 and mu_2."""
    if cell.status == "reproduced":
        return dynamics_note(cell)
    parts = [_window_range(cell), dynamics_note(cell)]
    alt = cell.extra_results.get("alt")
    if alt is not None:
        c = TABLE_IV_ALT[cell.row.split()[1]]
        e = alt.amplitude / cell.published - 1
        parts.append(f"with mu = {c:.4g}/Omega instead of eq. (33): simulated {alt.amplitude:.5g} "
                     f"(rel error {e:+.2e}, {'within' if abs(e) <= 5e-3 else 'outside'} 0.5%), per-window "
                     f"range [{alt.window_min:.4g}, {alt.amplitude:.4g}]")
    return "; ".join(p for p in parts if p)


def convergence_note(cell) -> str:
    """Steady cells with a dt-halved twin: the relative change (the discretisation error bound)."""
    h = cell.extra_results.get("half_dt")
    if h is None or cell.sim_value is None:
        return ""
    v = getattr(h, cell.quantity)
    return f"dt halved: {v:.7g} (rel change {v / cell.sim_value - 1:.1e})"
