"""Harmonic balance at the ends of its search, and which test decides ``stable`` (issue 28 item 2).

The STA's balance lives where arg W is in (-pi, -pi/2). As k1 grows (or k2 falls) its root moves to
the end where arg W = -pi, closer than floating point resolves w (G14: "no periodic solution" at
k1 = 1e10 and k2 = 1e-49). The references are scaling laws, not the solver's own output:

* on paper 000's loop W = 1/(s(mu s+1)^2), 1/W = -2 mu w^2 + j w (1 - mu^2 w^2), so N W = -1 splits
  into c k1 A^(-1/2) = 2 mu w^2 (real part) and 4 k2/(pi A w) = w (1 - mu^2 w^2) (imaginary part);
  eliminating A gives (mu w)^2 = 1/(1 + kappa), kappa = 16 k2/(pi c^2 k1^2), and then
  A = (c k1 mu/2)^2 (1 + kappa)^2: A/k1^2 -> (c mu/2)^2 and mu w -> 1 as kappa -> 0, and
  1 - mu w = kappa/2 to first order;
* on any loop, as kappa -> 0 the root tends to the phase crossover w_pc (Im W = 0), where the real
  part alone balances: A -> (c k1 |W(j w_pc)|)^2, the power-fractional (k2 = 0) answer.
"""

import argparse
import json
import math

import numpy as np
import pytest

from chatter_gym import FirstOrderSMC, Loop, PowerFractional, SuperTwisting, harmonic_balance
from chatter_gym.cli.hb import add_hb_parser
from chatter_gym.hb import IdealRelay, Saturation, design_sta
from chatter_gym.hb.describing_functions import SuperTwistingDF, power_constant
from chatter_gym.hb.results import PeriodicSolution
from chatter_gym.hb.solver import BALANCE_TOL

MU = 0.01
C = power_constant(0.5)


def balance_residual(loop, k1, k2, s):
    """|N(A, w) W(jw) + 1| evaluated here, from the DF and W's coefficients (not the solver's field)."""
    jw = 1j * s.frequency
    W = np.polyval(loop.W.num, jw) / np.polyval(loop.W.den, jw)
    return abs(complex(SuperTwistingDF(k1, k2)(s.amplitude, s.frequency)) * W + 1)


def kappa(k1, k2):
    return 16 * k2 / (math.pi * C * C * k1 * k1)


@pytest.mark.parametrize("k1", [1e3, 1e6, 1e10, 1e20, 1e49])
def test_sta_amplitude_grows_like_k1_squared_at_the_arg_minus_pi_end(k1):
    loop, k2 = Loop.second_order_actuator(mu=MU), 1.1
    res = harmonic_balance(loop, SuperTwisting(k1=k1, k2=k2))
    (s,) = res.solutions
    kap = kappa(k1, k2)
    law = (C * k1 * MU / 2) ** 2
    # A / law = (1 + kappa)^2 and 1 - mu w = kappa/2: both deviations vanish as k1^-2
    assert abs(s.amplitude / law - (1 + kap) ** 2) <= 1e-13
    assert abs(s.amplitude / law - 1) <= 3 * kap + 1e-13
    assert 0 <= 1 - MU * s.frequency <= kap + 1e-15
    assert balance_residual(loop, k1, k2, s) < BALANCE_TOL and s.residual < BALANCE_TOL
    assert s.stable and s.stability_test == "loeb"


def test_the_edge_search_resolves_the_distance_the_frequency_cannot_show():
    """At k1 = 1e10 the root is at w = 100 (1 - 2.3e-21): w prints as 100.0, the distance is reported."""
    k1, k2 = 1e10, 1.1
    (s,) = harmonic_balance(Loop.second_order_actuator(mu=MU), SuperTwisting(k1=k1, k2=k2)).solutions
    assert s.frequency == pytest.approx(1 / MU, rel=1e-15)
    # 1 - mu w = 1 - (1 + kappa)^(-1/2) = kappa/2 - 3 kappa^2/8 + ...
    assert s.extra["boundary_distance"] == pytest.approx(kappa(k1, k2) / 2, rel=1e-9)
    assert s.to_dict()["boundary_distance"] == s.extra["boundary_distance"]


@pytest.mark.parametrize("k2", [1e-10, 1e-49, 1e-50])
def test_sta_tends_to_the_k2_zero_answer(k2):
    loop, k1 = Loop.second_order_actuator(mu=MU), 1.5
    (s,) = harmonic_balance(loop, SuperTwisting(k1=k1, k2=k2)).solutions
    (s0,) = harmonic_balance(loop, SuperTwisting(k1=k1, k2=0.0)).solutions  # the power-fractional DF
    kap = kappa(k1, k2)
    assert s0.amplitude == pytest.approx((C * k1 * MU / 2) ** 2, rel=1e-14)
    assert abs(s.amplitude / s0.amplitude - 1) <= 3 * kap + 1e-14
    assert abs(s.frequency / s0.frequency - 1) <= kap + 1e-15
    assert balance_residual(loop, k1, k2, s) < BALANCE_TOL


def test_both_ends_on_a_type_zero_lag():
    r"""W = 1/(s+1)^3: arg W = -3 atan w, so the admissible band is w in (tan(pi/6), tan(pi/3)).
    k1 -> inf (or k2 -> 0) goes to the phase crossover sqrt(3), |W| = 1/8 there; k1 -> 0 goes to
    the end arg W = -pi/2 at 1/sqrt(3), where the imaginary part balances alone (Re 1/W -> 0):
    A -> 4 k2 |W|/(pi w) with |W| = (1 + 1/3)^(-3/2)."""
    loop = Loop.from_coefficients([1.0], [1.0, 3.0, 3.0, 1.0])
    w_pc, w_q = math.sqrt(3.0), 1 / math.sqrt(3.0)
    big = [harmonic_balance(loop, SuperTwisting(k1=k1, k2=1.0)).solutions[0] for k1 in (1e10, 1e20)]
    for k1, s in zip((1e10, 1e20), big):
        assert s.amplitude == pytest.approx((C * k1 / 8) ** 2, rel=1e-13)
        assert s.frequency == pytest.approx(w_pc, rel=1e-15)
        assert balance_residual(loop, k1, 1.0, s) < BALANCE_TOL
    assert big[1].amplitude / big[0].amplitude == pytest.approx(1e20, rel=1e-13)
    (pf,) = harmonic_balance(loop, PowerFractional(beta=1.0, rho=0.5)).solutions
    (s,) = harmonic_balance(loop, SuperTwisting(k1=1.0, k2=1e-30)).solutions
    assert s.amplitude == pytest.approx(pf.amplitude, rel=1e-13)
    for k1 in (1e-20, 1e-40):
        (s,) = harmonic_balance(loop, SuperTwisting(k1=k1, k2=1.0)).solutions
        assert s.amplitude == pytest.approx(4 * (4 / 3) ** -1.5 / (math.pi * w_q), rel=1e-13)
        assert s.frequency == pytest.approx(w_q, rel=1e-15)
        assert balance_residual(loop, k1, 1.0, s) < BALANCE_TOL


def test_interior_solutions_carry_no_boundary_distance():
    (s,) = harmonic_balance(Loop.second_order_actuator(mu=MU), SuperTwisting(k1=1.5, k2=1.1)).solutions
    assert "boundary_distance" not in s.extra and 50 < s.frequency < 60


# ---- which test decides ``stable``


def h_multiple() -> Loop:
    """python-control's ``H_multiple = H_simple * pade(5, 4) * 4``, H_simple = 1/(s^3 + 2 s^2 + 2 s + 1)."""
    n, T = 4, 5.0
    c = [math.factorial(2 * n - k) * math.factorial(n) / (math.factorial(2 * n) * math.factorial(k)
                                                          * math.factorial(n - k)) for k in range(n + 1)]
    num = np.array([c[k] * (-T) ** k for k in range(n + 1)][::-1])
    den = np.array([c[k] * T ** k for k in range(n + 1)][::-1])
    return Loop.from_coefficients(4 * num, np.polymul(den, [1.0, 2.0, 2.0, 1.0]))


def test_stable_says_which_test_decided_it():
    df_sol = harmonic_balance(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0)).solutions[0]
    assert df_sol.stability_test == "loeb" and df_sol.loeb_stable == df_sol.stable == (df_sol.stability_index < 0)
    exact = harmonic_balance(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0), method="exact").solutions[0]
    assert exact.stability_test == "floquet" and exact.loeb_stable is None
    assert exact.stable == (exact.stability_index < 1)  # the spectral radius
    d = df_sol.to_dict()
    assert d["stability_test"] == "loeb" and d["loeb_stable"] is d["stable"]
    with pytest.raises(ValueError, match="stability_test"):
        PeriodicSolution(1.0, 1.0, 0.5, True, -1.0, 0.0, stability_test="nyquist")


def test_floquet_check_on_h_multiple_relay():
    """Loeb calls all three relay cycles of H_multiple stable; the exact orbits' multipliers (closed
    form, no time steps) say only the w = 0.444 one is, as a simulation from any start shows (E4)."""
    from chatter_gym.orbits import floquet_check

    loop = h_multiple()
    res = harmonic_balance(loop, IdealRelay(1.0))
    assert [round(s.frequency, 2) for s in res.solutions] == [0.44, 1.33, 6.39]
    assert all(s.stable and s.stability_test == "loeb" for s in res.solutions)
    checked = floquet_check(res, loop)
    assert [s.stable for s in checked.solutions] == [True, False, False]
    for s in checked.solutions:
        f = s.extra["floquet"]
        assert s.stability_test == "floquet" and s.loeb_stable is True and f["found"]
        assert s.stable == (f["spectral_radius"] < 1)
    assert checked.predicted().frequency == pytest.approx(res.solutions[0].frequency)


def run_hb(argv, capsys):
    p = argparse.ArgumentParser(prog="chatter-gym")
    add_hb_parser(p.add_subparsers(dest="cmd", required=True))
    args = p.parse_args(["hb", *argv])
    return args.func(args), capsys.readouterr()


def test_cli_hb_floquet(capsys):
    loop = h_multiple()
    plant = [f"--plant-num={','.join(repr(float(x)) for x in loop.W.num)}",
             f"--plant-den={','.join(repr(float(x)) for x in loop.W.den)}", "--controller", "fosmc", "--M", "1"]
    rc, out = run_hb(plant + ["--json"], capsys)
    assert rc == 0 and [s["stability_test"] for s in json.loads(out.out)["solutions"]] == ["loeb"] * 3
    rc, out = run_hb(plant + ["--floquet", "--json"], capsys)
    sols = json.loads(out.out)["solutions"]
    assert rc == 0 and [s["stable"] for s in sols] == [True, False, False]
    assert all(s["stability_test"] == "floquet" and s["loeb_stable"] is True for s in sols)
    rc, out = run_hb(plant + ["--floquet"], capsys)
    assert rc == 0 and out.out.count("unstable by Floquet") == 2 and out.out.count("stable by Loeb") == 3
    rc, out = run_hb(plant, capsys)
    assert "stable by Loeb" in out.out and "--floquet" in out.out


def test_saturation_floquet_on_h_multiple_is_the_same_verdict():
    """The boundary-layer (saturation) cycles need shooting, from the HB solution."""
    from chatter_gym.orbits import floquet_check

    loop = h_multiple()
    checked = floquet_check(harmonic_balance(loop, Saturation(1.0, 1.0)), loop)
    assert [s.stable for s in checked.solutions] == [True, False]
    assert [s.loeb_stable for s in checked.solutions] == [True, True]


def test_floquet_check_leaves_a_neutral_multiplier_to_loeb(capsys):
    """The STA's integrator mode has the multiplier 1 - c k2 (c ~ 4 on paper 000's loop): the
    Floquet verdict at k2 = 1e-3 and 1e-6, with 1 - radius linear in k2; at k2 = 1e-49 the radius
    is 1 - 4e-49, below the multipliers' ~1e-9 accuracy, so Floquet decides nothing and Loeb's
    verdict stays, with the reason (a computed 1 + 4e-12 is not "unstable")."""
    from chatter_gym.orbits import floquet_check
    from chatter_gym.orbits._hb_check import MARGINAL_ATOL

    loop = Loop.second_order_actuator(mu=MU)
    slope = []
    for k2 in (1e-3, 1e-6):
        (s,) = floquet_check(harmonic_balance(loop, SuperTwisting(k1=1.5, k2=k2)), loop).solutions
        radius = s.extra["floquet"]["spectral_radius"]
        assert s.stability_test == "floquet" and s.stable and radius < 1 and "reason" not in s.extra["floquet"]
        slope.append((1 - radius) / k2)
    assert 3 < slope[0] < 5 and slope[1] == pytest.approx(slope[0], rel=0.02)
    (s,) = floquet_check(harmonic_balance(loop, SuperTwisting(k1=1.5, k2=1e-49)), loop).solutions
    f = s.extra["floquet"]
    assert f["found"] and abs(f["spectral_radius"] - 1) <= MARGINAL_ATOL and "neutral" in f["reason"]
    assert s.stability_test == "loeb" and s.stable and s.loeb_stable
    rc, out = run_hb(["--k2", "1e-49", "--floquet"], capsys)
    assert rc == 0 and "stable by Loeb" in out.out and "Floquet undecided" in out.out
    rc, out = run_hb(["--k2", "1e-6", "--floquet"], capsys)
    assert rc == 0 and "stable by Floquet (spectral radius 1 - 4e-06)" in out.out


# ---- design_sta's k1_bounds


@pytest.mark.parametrize("bounds", [(10, 1), (1, 1), (1,), (1, 2, 3), "ab", None, (0, 1), (1, math.nan)])
def test_design_sta_refuses_bad_k1_bounds_before_any_work(bounds, monkeypatch):
    import chatter_gym.hb.design as design

    def no_work(*a, **k):
        raise AssertionError("harmonic_balance called before k1_bounds was checked")

    monkeypatch.setattr(design, "harmonic_balance", no_work)
    loop = Loop.from_coefficients([1.0], [1.0, 3.0, 3.0, 1.0])
    with pytest.raises(ValueError, match="k1_bounds"):
        design_sta(1.0, loop=loop, k1_bounds=bounds)
    with pytest.raises(ValueError, match="k1_bounds"):
        design_sta(1.0, k1_bounds=bounds)  # paper 000's closed form: no loop, still checked


def test_design_sta_message_names_the_valid_form():
    with pytest.raises(ValueError, match=r"0 < lo < hi.*got \(10, 1\)"):
        design_sta(1.0, loop=Loop.from_coefficients([1.0], [1.0, 3.0, 3.0, 1.0]), k1_bounds=(10, 1))
