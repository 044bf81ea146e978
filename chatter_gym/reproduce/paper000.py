r"""Registry of paper 000 (Pérez-Ventura & Fridman): Tables I-V and the numbers in its text.

Definitions used (see docs/reproduction.md): amplitude sup|sigma| ("accuracy" of the output x),
frequency from whole periods between zero crossings, power the time mean of (dsigma/dt)^2 (this
is what Table V's FOSMC P = 926.899 is; eq. 10's A^2 w^2/2 gives 882.71). HB rows use the printed
constant 1.1128 (``constant="paper"``), which is what the printed HB digits need.
"""

from __future__ import annotations

import math

from ..designs import HB_AMPLITUDE_C1, K2_FACTOR, LEVANT_C1, M_FACTOR
from ..hb import (critical_mu, design_sta, fosmc_closed_form, k1_min_amplitude, k1_min_power, relay_orbits,
                  sta_closed_form)
from ..params import Disturbance, FirstOrderSMC, Loop, SuperTwisting
from .cells import Cell, SimSpec
from .notes import TABLE_IV_ALT, scaling_note, table4_alternative
from .printed000 import MU_IV, OMEGAS, TABLE_I, TABLE_II, TABLE_III, TABLE_IV, TABLE_V, TABLE_V_MU

__all__ = ["cells_000"]

P = "000"
QTY = {"A": "amplitude", "w": "frequency", "P": "power"}
SIM_TOL = 1e-3     # Tables II, III, V simulated: 0.1%
TABLE_I_TOL = 5e-3  # Table I: 0.5%


def _table_i() -> list[Cell]:
    out = []
    for (ctrl, mu), row in TABLE_I.items():
        for Om, text in zip(OMEGAS, row):
            c = (FirstOrderSMC(M_FACTOR) if ctrl == "FOSMC"   # M = 1.1 delta, delta = alpha = 1
                 else SuperTwisting(LEVANT_C1 * math.sqrt(Om), K2_FACTOR * Om))  # eq. (4), Delta = alpha Omega
            hb = ((lambda mu=mu: fosmc_closed_form(M_FACTOR, mu).amplitude) if ctrl == "FOSMC" else
                  (lambda mu=mu, c=c: sta_closed_form(c.k1, c.k2, mu, "paper").amplitude))
            spec = SimSpec(Loop.second_order_actuator(mu), c, Disturbance(1.0, Om), kind="limsup")
            # dt halved only where it is cheap (mu = 0.1: 4000 steps per disturbance period)
            extra = {"half_dt": SimSpec(spec.loop, c, spec.disturbance, kind="limsup", dt_factor=0.5)} if mu > 0.05 else {}
            out.append(Cell(P, "I", f"{ctrl} mu={mu:g}", f"Omega={Om:g}", "amplitude", float(text), hb=hb,
                            sim=spec, tol=TABLE_I_TOL, digits=text, explain=scaling_note, extra_sims=extra))
    return out


def _tables_ii_iii(name: str, table: dict) -> list[Cell]:
    out, Delta, mu = [], 10.0, 0.01
    for coef, texts in table.items():
        ctrl = SuperTwisting(coef * math.sqrt(Delta), K2_FACTOR * Delta)
        cf = (lambda ctrl=ctrl: sta_closed_form(ctrl.k1, ctrl.k2, mu, "paper"))
        spec = SimSpec(Loop.second_order_actuator(mu), ctrl)
        for i, q in enumerate("AwP"):
            col = f"k1={coef:g}sqrt(Delta)"
            out.append(Cell(P, name, f"HB {q}", col, QTY[q], float(texts[i]), check="hb",
                            hb=(lambda cf=cf, q=q: getattr(cf(), QTY[q])), digits=texts[i],
                            note="" if name == "II" else _hb_note(texts[i])))
            out.append(Cell(P, name, f"Simulations {q}", col, QTY[q], float(texts[3 + i]), sim=spec,
                            hb=(lambda cf=cf, q=q: getattr(cf(), QTY[q])), tol=SIM_TOL))
    return out


def _hb_note(text: str) -> str:
    if text in ("5.623e-3", "6.302e-3", "68.502"):
        return ("printed value is the HB value written to 4 decimals and then with its trailing 5 dropped "
                "(5.62351e-3 -> 5.6235e-3 -> 5.623e-3, docs/hb.md)")
    return ""


def _table_iv() -> list[Cell]:
    out = []
    for (ctrl, row), texts in TABLE_IV.items():
        for Om, text in zip(OMEGAS, texts):
            mu = MU_IV[row] / Om
            c = FirstOrderSMC(M_FACTOR) if ctrl == "FOSMC" else SuperTwisting(HB_AMPLITUDE_C1 * math.sqrt(Om), K2_FACTOR * Om)
            hb = ((lambda mu=mu: fosmc_closed_form(M_FACTOR, mu).amplitude) if ctrl == "FOSMC" else
                  (lambda mu=mu, c=c: sta_closed_form(c.k1, c.k2, mu, "paper").amplitude))
            extra = ({"alt": SimSpec(Loop.second_order_actuator(TABLE_IV_ALT[row] / Om), c, Disturbance(1.0, Om),
                                     kind="limsup")} if row in TABLE_IV_ALT else {})
            out.append(Cell(P, "IV", f"{ctrl} {row}", f"Omega={Om:g}", "amplitude", float(text), hb=hb,
                            sim=SimSpec(Loop.second_order_actuator(mu), c, Disturbance(1.0, Om), kind="limsup"),
                            tol=TABLE_I_TOL, digits=text, explain=table4_alternative, extra_sims=extra))
    return out


def _table_v() -> list[Cell]:
    out, delta = [], 60.0
    sta = design_sta(delta, None, "amplitude", round_coefficient=3, constant="paper")  # k1 = 2.127 sqrt(60)
    for (ctrl, q), texts in TABLE_V.items():
        for mu, text in zip(TABLE_V_MU, texts):
            if ctrl == "FOSMC":
                c = FirstOrderSMC(M_FACTOR * delta)
                hb = (lambda mu=mu, q=q: getattr(relay_orbits(Loop.second_order_actuator(mu), 66.0)
                                                 .predicted(), QTY[q]))
            else:
                c = SuperTwisting(sta.k1, sta.k2)
                hb = (lambda mu=mu, q=q: getattr(sta_closed_form(sta.k1, sta.k2, mu, "paper"), QTY[q]))
            out.append(Cell(P, "V", f"{ctrl} {q}", f"mu={mu:g}", QTY[q], float(text), hb=hb,
                            sim=SimSpec(Loop.second_order_actuator(mu), c), tol=SIM_TOL))
    return out


def _text() -> list[Cell]:
    """Numbers printed in the text: gain rules, Remarks 2-3, critical mu, Utkin's example (HB only)."""
    r2 = design_sta(1.0, 1.0, "amplitude", round_coefficient=3, constant="paper")
    r3 = design_sta(1.0, 1.0, "power", round_coefficient=3, constant="paper")
    sta60 = design_sta(60.0, 1.0, "amplitude", round_coefficient=3, constant="paper")
    k2 = K2_FACTOR
    rows = [("eq. 20", "k1/sqrt(k2)", "2.028", lambda: k1_min_amplitude(1.0, "paper")),
            ("eq. 23", "k1/sqrt(k2)", "1.434", lambda: k1_min_power(1.0, "paper")),
            ("Remark 2 (21)", "k1/sqrt(Delta)", "2.127", lambda: k1_min_amplitude(k2, "paper")),
            ("Remark 3 (24)", "k1/sqrt(Delta)", "1.504", lambda: k1_min_power(k2, "paper")),
            ("Remark 2", "A/(Delta mu^2)", "5.6023", lambda: r2.amplitude),
            ("Remark 2", "w mu sqrt(2)", "1", lambda: r2.frequency * math.sqrt(2)),
            ("Remark 2", "P/(Delta^2 mu^2)", "7.8464", lambda: r2.power),
            ("Remark 3", "A/(Delta mu^2)", "6.3025", lambda: r3.amplitude),
            ("Remark 3", "w mu sqrt(3)", "1", lambda: r3.frequency * math.sqrt(3)),
            ("Remark 3", "P/(Delta^2 mu^2)", "6.6203", lambda: r3.power),
            ("eq. 27", "mu* Delta/delta (amplitude)", "0.125", lambda: critical_mu(M_FACTOR, r2.k1, r2.k2, "amplitude", "paper")),
            ("eq. 30", "mu* Delta/delta (power)", "0.1924", lambda: critical_mu(M_FACTOR, r3.k1, r3.k2, "power", "paper")),
            ("V.B FOSMC", "A/mu", "42.017", lambda: fosmc_closed_form(66.0, 1.0).amplitude),
            ("V.B FOSMC", "P", "882.7102", lambda: fosmc_closed_form(66.0, 1.0).power),
            ("V.B STA", "A/mu^2", "336.135", lambda: sta60.amplitude),
            ("V.B STA", "P/mu^2", "28246.93", lambda: sta60.power),
            ("eq. 34", "mu* (amplitude)", "0.125", lambda: critical_mu(66.0, sta60.k1, sta60.k2, "amplitude", "paper")),
            ("eq. 34", "mu* (power)", "0.1768", lambda: critical_mu(66.0, sta60.k1, sta60.k2, "power", "paper"))]
    notes = {"0.1924": "HB gives 0.192450: the printed 0.1924 is truncated, not rounded (docs/hb.md)"}
    return [Cell(P, "text", row, col, "value", float(text), check="hb", hb=f, digits=text,
                 note=notes.get(text, "") if row == "eq. 30" else "") for row, col, text, f in rows]


def cells_000() -> list[Cell]:
    return (_table_i() + _tables_ii_iii("II", TABLE_II) + _tables_ii_iii("III", TABLE_III)
            + _table_iv() + _table_v() + _text())
