r"""Registry of paper 002 (Boiko & Fridman 2005): Example 1 and Table I.

Plant (s+1)/(s^2+s+1) (y = x1 + x2 is the sliding variable sigma), actuators 1/(0.01s+1) and
1/(0.0001s^2+0.01s+1); STA gamma = k2 = 0.8, lambda = k1 = 0.6 (Example 1); relay amplitude c = 1 and
PFSM beta = 1, q/p = 1/3 (the values of eqs. 6-7). The amplitude row reports sigma for the STA
columns but the plant output x1 = sigma/(s+1) for the relay column (docs/reproduction.md).
"""

from __future__ import annotations

from ..hb import harmonic_balance
from ..params import FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from .cells import Cell, SimSpec
from .notes import convergence_note
from .printed002 import ACT, EXAMPLE_1, PFSM_GAINS, PLANT, RELAY_M, STA_GAINS, TABLE_I

__all__ = ["cells_002"]

P = "002"
SIM_TOL = 5e-3  # 0.5% for the simulated frequency row


def _loop(act: str) -> Loop:
    return Loop.from_coefficients(*PLANT, *ACT[act])


def _hb(loop, ctrl, attr: str, x1: bool = False):
    def f():
        s = harmonic_balance(loop, ctrl, constant="paper").predicted()
        if s is None:
            return None
        v = getattr(s, attr)
        return v / abs(1j * s.frequency + 1) if x1 else v  # x1 = sigma/(s+1) at the chattering frequency
    return f


def _no_hb_solution(loop, ctrl):
    return lambda cell: harmonic_balance(loop, ctrl, constant="paper").predicted() is None


def _to_zero(cell) -> bool:
    """'Converging to infinity' / amplitude 0: halving dt raises the frequency and lowers the amplitude
    (a discretisation artefact of ideal sliding), or the loop stops oscillating altogether."""
    a, h, g = cell.sim_result, cell.extra_results["half_dt"], cell.extra_results["long"]
    if not (a.oscillating or h.oscillating):
        return g.amplitude < a.amplitude / 1.5  # sigma -> 0 (at most dt-limited switching, as for the relay)
    return h.frequency > 1.5 * a.frequency and h.amplitude < a.amplitude / 1.5


def _zero_note(cell) -> str:
    a, h, g = cell.sim_result, cell.extra_results["half_dt"], cell.extra_results["long"]
    return (f"t in [0, 2]: dt {a.dt:.3g}: w {a.frequency:.5g}, sup|sigma| {a.amplitude:.3g} (last window); "
            f"dt/2: w {h.frequency:.5g}, sup|sigma| {h.amplitude:.3g}; t in [0, 20]: w {g.frequency:.5g}, "
            f"sup|sigma| {g.amplitude:.3g} (last window); HB: no periodic solution (relative degree 2)")


def cells_002() -> list[Cell]:
    sta, relay, pfsm = SuperTwisting(*STA_GAINS), FirstOrderSMC(RELAY_M), PowerFractional(*PFSM_GAINS)
    a1, a2 = ACT
    L1, L2 = _loop(a1), _loop(a2)
    out = []
    ex = "Example 1"
    out.append(Cell(P, ex, "DF analysis", "STA, " + a1, "frequency", EXAMPLE_1["frequency"], check="hb",
                    hb=_hb(L1, sta, "frequency")))
    out.append(Cell(P, ex, "DF analysis", "STA, " + a1, "amplitude a_y", EXAMPLE_1["amplitude"], check="hb",
                    hb=_hb(L1, sta, "amplitude")))
    out.append(Cell(P, ex, "DF analysis", "STA, " + a1, "d(Delta sigma)/d(Delta a)", EXAMPLE_1["stability_index"], check="hb",
                    hb=_hb(L1, sta, "stability_index"),
                    note="ours is eq. (15) at the unrounded solution (a = 2.3273e-4); the printed -3.267e4 is eq. "
                         "(15) evaluated at the rounded a = 2.33e-4 (docs/hb.md)"))
    cols = [("STA, " + a1, L1, sta), ("STA, " + a2, L2, sta), ("FOSMC, " + a1, L1, relay),
            ("FOSMC, " + a2, L2, relay), ("PFSM, " + a1, L1, pfsm), ("PFSM, " + a2, L2, pfsm)]
    df_w, sim_w, amp = TABLE_I["Omega (DF analysis)"], TABLE_I["Omega (simulations)"], TABLE_I["amplitude"]
    T = "I"
    for (col, loop, ctrl), w_df, w_sim, a in zip(cols, df_w, sim_w, amp):
        steady = not isinstance(w_sim, str)
        if steady:
            spec = SimSpec(loop, ctrl)
            half = {"half_dt": SimSpec(loop, ctrl, dt_factor=0.5)}
        else:
            spec = SimSpec(loop, ctrl, t_final=2.0)
            half = {"half_dt": SimSpec(loop, ctrl, dt_factor=0.5, t_final=2.0),
                    "long": SimSpec(loop, ctrl, t_final=20.0)}
        if isinstance(w_df, str):
            out.append(Cell(P, T, "Omega (DF analysis)", col, "frequency", w_df, check="hb", hb=_hb(loop, ctrl, "frequency"),
                            expect=_no_hb_solution(loop, ctrl)))
        else:
            out.append(Cell(P, T, "Omega (DF analysis)", col, "frequency", w_df, check="hb",
                            hb=_hb(loop, ctrl, "frequency"), digits=f"{w_df:.2f}"))
        if steady:
            out.append(Cell(P, T, "Omega (simulations)", col, "frequency", w_sim, sim=spec, extra_sims=half,
                            hb=_hb(loop, ctrl, "frequency"), tol=SIM_TOL, explain=convergence_note))
        else:
            out.append(Cell(P, T, "Omega (simulations)", col, "frequency", w_sim, sim=spec, extra_sims=half,
                            expect=_to_zero, explain=_zero_note))
        if isinstance(a, str):
            out.append(Cell(P, T, "amplitude of plant output", col, "amplitude", a, sim=spec, extra_sims=half,
                            expect=_to_zero, explain=_zero_note))
        elif ctrl is sta:
            out.append(Cell(P, T, "amplitude of plant output", col, "amplitude", a, check="hb",
                            hb=_hb(loop, ctrl, "amplitude"), sim=spec, explain=_sigma_note))
        else:
            out.append(Cell(P, T, "amplitude of plant output", col, "amplitude of x1", a, check="hb",
                            hb=_hb(loop, ctrl, "amplitude", x1=True), sim=SimSpec(loop, ctrl, output="x1"),
                            extra_sims={"sigma": spec}, explain=_x1_note))
    return out


def _sigma_note(cell) -> str:
    return (f"printed value is the DF amplitude a_y of sigma = y (eq. 14); the simulated sup|sigma| is "
            f"{cell.sim_value:.4g} ({cell.sim_value / cell.published - 1:+.1%})")


def _x1_note(cell) -> str:
    s = cell.extra_results["sigma"]
    txt = (f"x1 = sigma/(s+1) (the plant output): DF {cell.hb_value:.4g}, simulated sup|x1| {cell.sim_value:.4g}; "
           f"sigma itself: simulated sup {s.amplitude:.4g}")
    if cell.status != "reproduced":
        txt += ("; the printed digits 1.24 are the DF value truncated (1.248e-5 for x1, 1.248e-3 for sigma), "
                "the exponent -6 matches neither variable: a misprint")
    return txt
