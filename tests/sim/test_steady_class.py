"""Issue 28, class 1: a reported result is a steady result, or says it is not (findings G1, G7).

The paper-000 loop scales exactly with its actuator: with mu -> c mu, time scales by c and, for
the STA, sigma by c^2 (so amplitude ~ mu^2, frequency ~ 1/mu, power ~ mu^2); for the relay sigma
scales by c (amplitude ~ mu, power constant). The transient from the fixed sigma0 = 1 does not
scale, so a stop rule that follows the chattering period alone reported the transient at
mu <= 3e-5 (G1: amplitude 0.62 where 6.4e-10 is right, exit 0). Every mu must give the scaled
answer, or a result flagged steady=False with an UnsteadyWarning."""

import json
import warnings

import pytest

from chatter_gym import FirstOrderSMC, Loop, SuperTwisting, simulate
from chatter_gym.cli import main
from chatter_gym.cli.simulate import UNSTEADY_EXIT
from chatter_gym.sim import budget
from chatter_gym.sim.budget import StepBudgetError, UnresolvedStepWarning
from chatter_gym.sim.steady import UnsteadyWarning
from chatter_gym.sim.stepsize import settling_time

STA = SuperTwisting(k1=1.5, k2=1.1)  # the CLI's default STA
RELAY = FirstOrderSMC(M=1.0)
MU_REF = 0.01
#: (controller, exponent of c in sigma): the STA's sigma ~ c^2, the relay's ~ c
SCALINGS = {"sta": (STA, 2), "fosmc": (RELAY, 1)}


def _quiet(loop, ctrl, **kw):
    """simulate, returning the result and the UnsteadyWarnings it gave."""
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        r = simulate(loop, ctrl, **kw)
    return r, [w for w in caught if issubclass(w.category, UnsteadyWarning)]


@pytest.fixture(scope="module")
def reference():
    out = {}
    for name, (ctrl, _) in SCALINGS.items():
        r, unsteady = _quiet(Loop.second_order_actuator(MU_REF), ctrl)
        assert r.steady and r.oscillating and not unsteady
        out[name] = r
    return out


def _assert_scaled(r, ref, c, p):
    assert r.steady and r.oscillating and not r.diverged and not r.growing and r.resolved
    assert r.amplitude == pytest.approx(ref.amplitude * c ** p, rel=1e-5)
    assert r.frequency == pytest.approx(ref.frequency / c, rel=1e-5)
    assert r.power == pytest.approx(ref.power * c ** (2 * p - 2), rel=1e-5)
    assert r.window == pytest.approx(ref.window * c, rel=1e-9)  # the step need not scale (mu > 1: finer)


@pytest.mark.parametrize("mu", [1e-6, 3e-6, 1e-5, 3e-5, 1e-4, 1e-3, 1.0, 1e2, 1e4, 1e8])
def test_sta_mu_scaling_gives_the_scaled_answer(reference, mu):
    # G1: mu = 1e-5 reported the transient (amplitude 0.62, frequency 0) as the result, exit 0;
    # mu = 1e4 was diverged at t = 7.4e4 s (its orbit, 6e8 times sigma0, passed the bound of 1e12)
    r, unsteady = _quiet(Loop.second_order_actuator(mu), STA)
    assert not unsteady
    _assert_scaled(r, reference["sta"], mu / MU_REF, 2)


@pytest.mark.parametrize("mu", [1e-6, 3e-5, 1e2])
def test_relay_mu_scaling_gives_the_scaled_answer(reference, mu):
    # G1 for the FOSMC: mu = 1e-6 reported 0.975
    r, unsteady = _quiet(Loop.second_order_actuator(mu), RELAY)
    assert not unsteady
    _assert_scaled(r, reference["fosmc"], mu / MU_REF, 1)


def test_the_stop_rule_follows_the_slowest_time_scale_not_the_actuator():
    # the transient from sigma0 = 1 lasts ~1 s whatever mu; the run cap follows that, not 200 windows of mu
    scales = [settling_time(Loop.second_order_actuator(mu), STA) for mu in (1e-2, 1e-5, 1e-8)]
    assert scales[1] == pytest.approx(scales[0], rel=0.05) and scales[2] == pytest.approx(scales[0], rel=0.05)
    r, _ = _quiet(Loop.second_order_actuator(1e-5), STA)
    assert r.t_final > scales[1]  # the run outlasted the transient (was 0.254 s: 200 windows of 1.26e-3 s)


@pytest.mark.parametrize("mu", [1e-6, 1e-7, 1e-30])
def test_a_run_cut_by_the_budget_is_flagged_not_steady(monkeypatch, mu):
    # with a small budget the transient cannot finish: the result must say so (steady=False and a
    # warning naming the budget), or the run is refused up front. mu = 1e-30 was steady=True with
    # amplitude 1 (= sigma0): its windows of 1e-28 s saw sigma drift at 1.5/s and called that rest
    monkeypatch.setattr(budget, "MAX_STEPS", 2_000_000)
    try:
        r, unsteady = _quiet(Loop.second_order_actuator(mu), STA)
    except StepBudgetError:
        return
    assert not r.steady and len(unsteady) == 1 and "step budget" in str(unsteady[0].message)


def test_a_short_fixed_t_final_is_flagged_a_transient():
    r, unsteady = _quiet(Loop.second_order_actuator(1e-5), STA, t_final=0.1)
    assert not r.steady and len(unsteady) == 1
    assert "may be a transient" in str(unsteady[0].message) and "t_final" in str(unsteady[0].message)


def test_sta_on_a_double_integrator_is_flagged_growing():
    # G7: the STA cannot hold 1/s^2; sigma grew from 1 to 3.4e7 and was reported diverged=false, no warning
    r, unsteady = _quiet(Loop.from_coefficients([1.0], [1.0, 0.0, 0.0]), STA)
    assert not r.steady and not r.diverged and r.growing and r.amplitude > 1e6
    assert len(unsteady) == 1 and "kept growing" in str(unsteady[0].message)


def test_a_converging_loop_is_not_flagged_growing():
    # from below its orbit the amplitude rises to it: steady, not growing
    r, unsteady = _quiet(Loop.second_order_actuator(0.01), STA, x0=1e-9)
    assert r.steady and not r.growing and not unsteady


def test_cli_warns_on_stderr_and_require_steady_exits_non_zero(capsys):
    argv = ["simulate", "--json", "--plant-num", "1", "--plant-den", "1,0,0"]
    rc = main(argv)
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert rc == 0 and not d["steady"] and d["growing"]
    assert "warning: not a steady result" in err and any("kept growing" in w for w in d["warnings"])
    rc = main(argv + ["--require-steady"])
    out, err = capsys.readouterr()
    assert rc == UNSTEADY_EXIT and json.loads(out)["growing"] and "not a steady result" in err
    rc = main(["simulate", "--mu", "1e-5", "--t-final", "0.05"])  # text output says it too
    out, err = capsys.readouterr()
    assert rc == 0 and "NOT STEADY" in out and "not a steady result" in err


def test_cli_small_mu_reports_the_scaled_chattering(capsys, reference):
    rc = main(["simulate", "--json", "--mu", "1e-5", "--require-steady"])
    out, err = capsys.readouterr()
    d = json.loads(out)
    assert rc == 0 and d["steady"] and d["warnings"] == [] and "not a steady" not in err
    assert d["amplitude"] == pytest.approx(reference["sta"].amplitude * 1e-6, rel=1e-5)  # 6.394e-10


def test_a_huge_lag_is_no_divergence_at_t0(capsys):
    # G7: 1/(1e49 s + 1) was diverged=true at t = 0 (dt = 3.1e47 s cannot resolve the STA's integral
    # part, which moves sigma on 3e24 s); at the step that does, the run does not fit: a clear refusal
    loop = Loop.from_coefficients([1.0], [1e49, 1.0])
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # scipy's badly-conditioned-coefficients warning
        with pytest.raises(StepBudgetError, match="does not resolve the controller's time scale"):
            simulate(loop, STA)
    rc = main(["simulate", "--json", "--plant-num", "1", "--plant-den", "1e49,1"])
    out, err = capsys.readouterr()
    assert rc == 2 and out == "" and "controller's time scale (3.02e+24 s" in err and "raise dt" not in err
    with warnings.catch_warnings(record=True) as caught:  # a fixed step: flagged, with the step that would do
        warnings.simplefilter("always")
        r = simulate(loop, STA, dt=3e47)
    assert r.diverged and not r.resolved and not r.steady
    assert any(issubclass(w.category, UnresolvedStepWarning) and "7.54e+23" in str(w.message) for w in caught)
