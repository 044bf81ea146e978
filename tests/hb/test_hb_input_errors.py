"""Bad inputs to ``hb``/``design`` (the command line and the Python API) and to the HB solver: each
call gets a correct result or a ValueError naming the parameter, never a traceback or a silent
answer. Also the solver docstring's statement of what python-control's threshold misses."""

import inspect
import json
import types

import numpy as np
import pytest
import scipy.signal as ss

from chatter_gym import Disturbance, FirstOrderSMC, Loop, SuperTwisting, simulate, simulate_batch
from chatter_gym.cli import main
from chatter_gym.hb import IdealRelay, design_sta, harmonic_balance
from chatter_gym.hb import solver as solver_module

W = ([1.0], [1.0, 2.0, 1.0, 0.0])  # 1/(s (s+1)^2): relay cycle (0.6366, 1)


def _run(capsys, *argv):
    rc = main(list(argv))
    out, err = capsys.readouterr()
    return rc, out, err


@pytest.mark.parametrize("argv, name", [
    (["--alpha", "-1"], "alpha"), (["--alpha", "nan"], "alpha"), (["--alpha=-inf"], "alpha"),
    (["--Omega", "-1"], "Omega"), (["--Omega", "0"], "Omega"), (["--Omega", "nan"], "Omega"),
    (["--Omega", "inf"], "Omega"),
])
def test_design_checks_alpha_and_omega(capsys, argv, name):
    rc, out, err = _run(capsys, "design", "--json", *argv)
    assert rc == 2 and out == "" and name in err


@pytest.mark.parametrize("argv, name", [
    (["design", "--alpha", "1e300"], "alpha"), (["design", "--Delta", "1e160"], "Delta"),
    (["design", "--k2-factor", "1e300"], "k2_factor"), (["design", "--alpha", "1", "--Omega", "1e300"], "Omega"),
    (["design", "--alpha", "1e-300"], "alpha"), (["design", "--Delta", "1e-300"], "Delta"),
    (["design", "--k2-factor", "1e-300"], "k2_factor"), (["design", "--alpha", "1", "--Omega", "1e-300"], "Omega"),
    (["hb", "--k1", "1e160"], "k1"), (["hb", "--controller", "pfsm", "--beta", "1e300"], "beta"),
    (["hb", "--alpha", "1e-160"], "alpha"),
])
def test_extreme_magnitudes_are_named_errors_not_tracebacks(capsys, argv, name):
    rc, _, err = _run(capsys, *argv)
    assert rc == 2 and name in err and "Traceback" not in err
    with pytest.raises(ValueError, match="Delta"):
        design_sta(1e300, 0.01)


@pytest.mark.parametrize("argv, name", [
    (["--controller", "fosmc", "--hysteresis", "1e-300"], "hysteresis"), (["--k2", "1e-300"], "k2"),
    (["--controller", "pfsm", "--beta", "1e-300"], "beta"), (["--controller", "fosmc", "--M", "1e300"], "M"),
    (["--alpha", "1e300"], "alpha"), (["--controller", "fosmc", "--method", "exact", "--M", "1e300"], "M"),
])
def test_out_of_scale_inputs_are_rejected_not_answered(capsys, argv, name):
    rc, out, err = _run(capsys, "hb", "--json", *argv)
    assert rc == 2 and out == "" and name in err and "1e-50" in err


def test_small_but_in_scale_hysteresis_still_solves(capsys):
    rc, out, _ = _run(capsys, "hb", "--json", "--controller", "fosmc", "--hysteresis", "1e-12")
    d = json.loads(out)
    assert rc == 0 and d["solutions"] and d["solutions"][0]["frequency"] == pytest.approx(100, rel=1e-3)


@pytest.mark.parametrize("argv, name", [
    (["simulate", "--mu", "1e-300"], "mu"), (["hb", "--mu", "1e-300"], "mu"), (["design", "--mu", "1e-300"], "mu"),
    (["simulate", "--mu", "1e300"], "mu"), (["design", "--round", "-1"], "round"), (["design", "--round", "-3"], "round"),
])
def test_messages_name_the_parameter(capsys, argv, name):
    rc, _, err = _run(capsys, *argv)
    assert rc == 2 and name in err and "Array must not contain" not in err


def test_text_coefficients_are_refused_not_split():
    for num, den in (("1", "25"), ("10", [1, 0]), ([1], "25")):
        with pytest.raises(ValueError, match="text"):
            Loop.from_coefficients(num, den)


LOOP = Loop.second_order_actuator(0.01)
STA = SuperTwisting(1.5, 1.1)


@pytest.mark.parametrize("call, name", [
    (lambda: simulate(None, STA), "loop"), (lambda: simulate("x", STA), "loop"), (lambda: simulate([LOOP], STA), "loop"),
    (lambda: simulate(LOOP, STA, "x"), "disturbance"), (lambda: simulate(LOOP, STA, {}), "disturbance"),
    (lambda: simulate(LOOP, STA, LOOP), "disturbance"), (lambda: simulate(LOOP, STA, periods="20"), "periods"),
    (lambda: simulate(LOOP, STA, max_windows=1.5), "max_windows"), (lambda: simulate(LOOP, STA, record_every=-1),
                                                                    "record_every"),
    (lambda: simulate(LOOP, STA, x0=1 + 2j), "x0"), (lambda: simulate(LOOP, STA, dt=1e-4 + 1j), "dt"),
    (lambda: simulate(LOOP, STA, t_final=1 + 1j), "t_final"), (lambda: simulate(LOOP, STA, x0=[1.0]), "x0"),
    (lambda: simulate(LOOP, STA, rtol=-1), "rtol"), (lambda: simulate(LOOP, STA, rtol=float("nan")), "rtol"),
    (lambda: simulate(LOOP, STA, max_windows=-5), "max_windows"), (lambda: simulate_batch([], []), "loops"),
    (lambda: design_sta(1, 0.01, round_coefficient=float("inf")), "round_coefficient"),
    (lambda: design_sta(1, 0.01, round_coefficient=[1]), "round_coefficient"),
    (lambda: design_sta(1, 0.01, round_coefficient=1j), "round_coefficient"),
    (lambda: design_sta(1, mu=1e300), "mu"), (lambda: design_sta(1, mu="1.5"), "mu"),
    (lambda: Loop(LOOP.plant, mu=0.01), "mu"),
])
def test_wrong_types_are_value_errors_naming_the_argument(call, name):
    with pytest.raises(ValueError, match=name):
        call()


def test_simulate_still_runs_the_good_call():
    r = simulate(LOOP, STA, Disturbance(0.0), periods=8)
    assert r.steady and r.resolved and r.amplitude > 0


class _DiscreteTF:  # duck-typed python-control tf(num, den, dt=0.1): num[i][j], den[i][j], dt
    def __init__(self):
        self.num, self.den, self.dt = [[np.array([1.0])]], [[np.array([1.0, 2.0, 1.0, 0.0])]], 0.1


@pytest.mark.parametrize("system", [ss.dlti([1.0], [1.0, 2.0, 1.0, 0.0], dt=0.1), _DiscreteTF()])
def test_discrete_time_systems_are_rejected(system):
    with pytest.raises(ValueError, match=r"loop_or_W.*continuous-time"):
        harmonic_balance(system, FirstOrderSMC(1.0))


def test_continuous_systems_still_solve():
    for system in (ss.lti([1.0], [1.0, 2.0, 1.0, 0.0]), types.SimpleNamespace(num=[[[1.0]]], den=[[[1, 2, 1, 0]]], dt=0)):
        s = harmonic_balance(system, FirstOrderSMC(1.0)).predicted()
        assert s.amplitude == pytest.approx(2 / np.pi, rel=1e-12) and s.frequency == pytest.approx(1.0, rel=1e-12)


@pytest.mark.parametrize("num", [[1 + 2j], [1j]])
def test_complex_coefficients_are_rejected(num):
    with pytest.raises(ValueError, match="complex"):
        harmonic_balance((num, W[1]), FirstOrderSMC(1.0))


def test_constant_is_validated_for_relays():
    with pytest.raises(ValueError, match="constant"):
        harmonic_balance(W, FirstOrderSMC(1.0), constant="bogus")


def test_ideal_relay_refuses_text():
    with pytest.raises(ValueError, match="M"):
        IdealRelay("1")
    with pytest.raises(ValueError, match=r"\bA\b"):
        IdealRelay(1.0)("x")


def test_error_messages_show_the_amplitude_in_full():
    from chatter_gym.hb import RelayWithHysteresis

    with pytest.raises(ValueError, match=r"0\.999999999999"):
        RelayWithHysteresis(1.0, 1.0)(1 - 1e-12)


def test_solver_docstring_states_python_controls_misses_correctly():
    doc = inspect.getdoc(solver_module)
    assert "0.001" in doc and r"\mu \le 0.01" not in doc
