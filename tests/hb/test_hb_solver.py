import math

import numpy as np
import pytest
import scipy.signal as ss
from hb_helpers import printed
from hypothesis import given, settings
from hypothesis import strategies as st

from chatter_gym.hb import (BALANCE_TOL, IdealRelay, PowerFractionalDF, RelayWithHysteresis, Saturation,
                            SuperTwistingDF, fosmc_closed_form, harmonic_balance, sta_closed_form, stability_index)
from chatter_gym.params import FirstOrderSMC, Loop, PowerFractional, SuperTwisting, TransferFunction
from chatter_gym.reproduce.printed002 import ACT, PLANT

ACT1, ACT2 = ACT.values()  # 002 Example 1 and Table I (the one printed copy)


def loop002(act):
    return Loop(TransferFunction(*PLANT), TransferFunction(*act))


def balance(res):
    for s in res.solutions:
        N = complex(res.nonlinearity(s.amplitude, s.frequency))
        assert abs(N * complex(res.W(1j * s.frequency)) + 1) < BALANCE_TOL
        assert s.residual < BALANCE_TOL


@pytest.mark.parametrize("mu", [10.0, 1.0, 1e-2, 1e-3, 1e-5])
def test_general_solver_reproduces_closed_forms(mu):
    for M in (0.5, 66.0):
        res = harmonic_balance(Loop.second_order_actuator(mu), FirstOrderSMC(M))
        cf = fosmc_closed_form(M, mu)
        (s,) = res.solutions
        for k in ("amplitude", "frequency", "power"):
            assert getattr(s, k) == pytest.approx(getattr(cf, k), rel=1e-10)
        assert s.stable
        balance(res)
    for k1, k2 in [(6.726, 11.0), (1.0, 1.0), (30.0, 0.1)]:
        for constant in ("exact", "paper"):
            res = harmonic_balance(Loop.second_order_actuator(mu), SuperTwisting(k1, k2), constant=constant)
            cf = sta_closed_form(k1, k2, mu, constant)
            (s,) = res.solutions
            for k in ("amplitude", "frequency", "power"):
                assert getattr(s, k) == pytest.approx(getattr(cf, k), rel=1e-10)
            balance(res)


def test_accepts_all_loop_types():
    mu = 0.01
    ref = harmonic_balance(Loop.second_order_actuator(mu), SuperTwisting(2.0, 3.0)).solutions[0]
    num, den = (1.0,), (mu * mu, 2 * mu, 1.0, 0.0)
    for W in [TransferFunction(num, den), (num, den), ss.lti(num, den), ss.lti(num, den).to_ss()]:
        s = harmonic_balance(W, SuperTwisting(2.0, 3.0)).solutions[0]
        assert s.frequency == pytest.approx(ref.frequency, rel=1e-10)
        assert s.amplitude == pytest.approx(ref.amplitude, rel=1e-9)


# 000 Tables II and III, HB rows (Delta = 10, mu = 0.01, k2 = 1.1 Delta); the paper uses c = 1.1128
TABLE_II = [(1.5, "6.314e-3", "57.632", "6.620e-2"), (2.127, "5.602e-3", "70.711", "7.846e-2"),
            (2.5, "5.750e-3", "76.164", "9.589e-2")]
TABLE_III = [(1.0, "9.447e-3", "42.547", "8.078e-2"), (1.504, "6.302e-3", "57.735", "6.620e-2"),
             (2.0, "5.623e-3", "68.502", "7.420e-2")]


@pytest.mark.parametrize("f,A,w,P", TABLE_II + TABLE_III)
def test_000_tables_II_III(f, A, w, P):
    """Every HB entry reproduces with c = 1.1128 when the values are first written to 4 decimals of the
    printed mantissa and a trailing 5 is then dropped (5.62351e-3 -> 5.6235 -> 5.623, 6.30255e-3 -> 6.3025
    -> 6.302, 68.50254 -> 68.5025 -> 68.502). Plain rounding reproduces the other 15 of the 18 entries."""
    Delta = 10.0
    res = harmonic_balance(Loop.second_order_actuator(0.01), SuperTwisting(f * math.sqrt(Delta), 1.1 * Delta),
                           constant="paper")
    (s,) = res.solutions
    assert s.stable
    for value, text in ((s.amplitude, A), (s.frequency, w), (s.power, P)):
        assert printed(value, text, guard=True)
        assert printed(value, text) is not ((f, text) in {(1.504, "6.302e-3"), (2.0, "5.623e-3"), (2.0, "68.502")})


def test_000_tables_need_the_printed_constant():
    """With the exact constant 1.11284 the frequencies move in the 5th digit: the tables used 1.1128."""
    s = harmonic_balance(Loop.second_order_actuator(0.01), SuperTwisting(1.5 * math.sqrt(10), 11.0)).solutions[0]
    assert not printed(s.frequency, "57.632") and printed(s.frequency, "57.634")


def test_002_example_1():
    res = harmonic_balance(loop002(ACT1), SuperTwisting(0.6, 0.8), constant="paper")  # lambda, gamma
    (s,) = res.solutions
    assert printed(s.frequency, "66.16") and printed(s.amplitude, "2.33e-4")
    assert s.stable
    balance(res)
    # at the unrounded solution eq. (15) gives -3.270e4; the printed -3.267e4 is eq. (15) evaluated at the
    # printed (rounded) amplitude a_y = 2.33e-4 (h1 ~ a^-3/2, a^-2 make it sensitive to that rounding)
    assert printed(s.stability_index, "-3.270e4")
    lam = stability_index(loop002(ACT1), SuperTwisting(0.6, 0.8), 2.33e-4, s.frequency, constant="paper")
    assert printed(lam, "-3.267e4")


def test_002_table_I_df_row():
    sta2 = harmonic_balance(loop002(ACT2), SuperTwisting(0.6, 0.8), constant="paper").solutions
    assert len(sta2) == 1 and printed(sta2[0].frequency, "55.18") and printed(sta2[0].amplitude, "4.81e-4")
    for ctrl in (FirstOrderSMC(1.0), PowerFractional(1.0, 1 / 3)):
        r2 = harmonic_balance(loop002(ACT2), ctrl, constant="paper")
        assert len(r2.solutions) == 1 and printed(r2.solutions[0].frequency, "100.00") and r2.solutions[0].stable
        r1 = harmonic_balance(loop002(ACT1), ctrl)
        assert not r1.exists and "relative degree 2" in r1.reason
        assert r1.to_dict()["solutions"] == []


def test_no_solution_reasons():
    r = harmonic_balance(((1.0,), (1.0, 1.0)), SuperTwisting(1.0, 1.0))
    assert not r.exists and "relative degree 1" in r.reason
    # saturation of slope k = M/eps on 1/(s(mu s+1)^2): the phase crossover is w = 1/mu, where
    # W = -mu/2, so N(A) = 2/mu has a solution iff k > 2/mu; below, the loop is stable in the linear zone
    mu = 0.01
    for k, exists in ((0.5 * 2 / mu, False), (0.99 * 2 / mu, False), (1.01 * 2 / mu, True), (4 / mu, True)):
        r = harmonic_balance(Loop.second_order_actuator(mu), FirstOrderSMC(1.0, boundary_layer=1.0 / k))
        assert r.exists == exists, (k, r.reason)
        assert exists or "linear zone" in r.reason


def test_saturation_and_hysteresis_solutions():
    loop = Loop.second_order_actuator(0.01)
    sat = harmonic_balance(loop, FirstOrderSMC(1.0, boundary_layer=1e-4))
    (s,) = sat.solutions
    assert s.frequency == pytest.approx(100.0, rel=1e-12) and s.amplitude > 1e-4 and s.stable
    balance(sat)
    hyst = harmonic_balance(loop, FirstOrderSMC(1.0, hysteresis=1e-3))
    (h,) = hyst.solutions
    assert h.frequency < 100.0 and h.stable
    assert complex(hyst.W(1j * h.frequency)).imag == pytest.approx(-math.pi * 1e-3 / 4, rel=1e-9)
    balance(hyst)


def test_multiple_crossings_and_unstable_solution():
    # conditionally stable loop (s+1)^2 / (s (100s+1)^2 (0.01s+1)^3): the phase crosses -180 deg three times,
    # and Loeb's criterion alternates stable / unstable / stable as the Nyquist plot crosses from below/above
    num = np.polymul([1.0, 1.0], [1.0, 1.0])
    den = np.polymul(np.polymul([1.0, 0.0], np.polymul([100.0, 1.0], [100.0, 1.0])),
                     np.polymul([0.01, 1.0], np.polymul([0.01, 1.0], [0.01, 1.0])))
    res = harmonic_balance((num, den), FirstOrderSMC(1.0))
    assert [s.stable for s in res.solutions] == [True, False, True]
    assert [round(s.frequency, 4) for s in res.solutions] == [0.0102, 1.0106, 56.1793]
    balance(res)


def test_python_control_blind_spot_small_mu():
    for mu in (1e-2, 1e-3, 1e-6):
        (s,) = harmonic_balance(Loop.second_order_actuator(mu), FirstOrderSMC(1.0)).solutions
        assert s.frequency == pytest.approx(1 / mu, rel=1e-12)


def test_bad_input():
    with pytest.raises(ValueError, match="method"):
        harmonic_balance(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0), method="tsypkin")
    with pytest.raises(ValueError, match="loop_or_W"):
        harmonic_balance("1/s", FirstOrderSMC(1.0))
    with pytest.raises(ValueError, match="method='exact'"):
        harmonic_balance(Loop.second_order_actuator(0.1), SuperTwisting(1.0, 1.0), method="exact")
    with pytest.raises(ValueError, match="constant"):
        harmonic_balance(Loop.second_order_actuator(0.1), SuperTwisting(1.0, 1.0), constant="1.1128")


# ---------------------------------------------------------------- property test against brute force
def _brute_force(W, df, n=40000):
    w = np.geomspace(1e-4, 1e6, n)
    Wj = W(1j * w)
    if isinstance(df, SuperTwistingDF):
        V = 1 / Wj
        ok = (V.real < 0) & (V.imag > 0)
        with np.errstate(all="ignore"):
            f = 4 * df.k2 / (math.pi * w * V.imag) - (df.c * df.k1 / -V.real) ** (1 / (1 - df.rho))
    elif isinstance(df, RelayWithHysteresis):
        ok, f = Wj.real < 0, Wj.imag + math.pi * df.b / (4 * df.M)
    else:
        ok, f = Wj.real < 0, Wj.imag
        if isinstance(df, Saturation):
            ok &= np.abs(Wj) * df.M / df.eps > 1
    i = np.flatnonzero(ok[:-1] & ok[1:] & np.isfinite(f[:-1]) & np.isfinite(f[1:]) & (f[:-1] * f[1:] < 0))
    return w[i]


@st.composite
def loops_and_dfs(draw):
    poles = []
    for _ in range(draw(st.integers(1, 3))):
        if draw(st.booleans()):
            poles.append([1.0, 10 ** draw(st.floats(-2, 3))])
        else:
            wn, z = 10 ** draw(st.floats(-2, 3)), draw(st.floats(0.05, 1.5))
            poles.append([1.0, 2 * z * wn, wn * wn])
    if draw(st.booleans()):
        poles.append([1.0, 0.0])  # integrator, as in paper 000
    den = [1.0]
    for p in poles:
        den = np.polymul(den, p)
    num = [1.0]
    for _ in range(draw(st.integers(0, max(0, len(den) - 3)))):
        num = np.polymul(num, [1.0, 10 ** draw(st.floats(-2, 3))])
    num = np.asarray(num) * 10 ** draw(st.floats(-2, 4))
    W = TransferFunction(tuple(num), tuple(den))
    g = 10 ** draw(st.floats(-2, 2))
    kind = draw(st.sampled_from(["relay", "hyst", "sat", "pfsm", "sta", "sta_rho"]))
    A_scale = g * abs(complex(W(1j * 10.0)))
    df = {"relay": lambda: IdealRelay(g), "hyst": lambda: RelayWithHysteresis(g, 0.1 * A_scale),
          "sat": lambda: Saturation(g, 0.01 * A_scale), "pfsm": lambda: PowerFractionalDF(g, 1 / 3),
          "sta": lambda: SuperTwistingDF(g, 10 ** draw(st.floats(-2, 2)), 0.5),
          "sta_rho": lambda: SuperTwistingDF(g, 10 ** draw(st.floats(-2, 2)), draw(st.floats(0.3, 0.9)))}[kind]()
    return W, df


@settings(max_examples=60, deadline=None)
@given(loops_and_dfs())
def test_property_balance_and_no_missed_solution(case):
    W, df = case
    res = harmonic_balance(W, df)
    balance(res)
    found = [s.frequency for s in res.solutions]
    for wb in _brute_force(W, df):
        assert any(abs(wb - w) <= 1e-3 * wb for w in found), (wb, found, res.reason)
