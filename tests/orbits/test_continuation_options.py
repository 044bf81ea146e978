"""The continuation's options are checked before any work (G16): a non-finite target, one the family
refuses (mu <= 0), ds <= 0, max_points < 2, ... are ValueErrors naming the option; and the first step
is not scaled by the target, so a far target finds the fold a near one finds (hypothesis on both)."""

import math

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from orbit_systems import fold_loop

from chatter_gym.cli import main
from chatter_gym.orbits import _continuation, continuation, parameter_family
from chatter_gym.orbits._continuation import check_continuation_options, parameter_scale
from chatter_gym.params import FirstOrderSMC, Loop

B_STAR = 1.444816  # the fold of fold_loop()'s relay orbits in the hysteresis (test_orbits_continuation.py)
RELAY_FAMILY, B0 = parameter_family(fold_loop(), FirstOrderSMC(1.0, hysteresis=1.2), "hysteresis")
MU_FAMILY, MU0 = parameter_family(Loop.second_order_actuator(0.01), FirstOrderSMC(1.0, hysteresis=1e-4), "mu")


class Reached(Exception):
    """Raised by the patched branch set-up: the options passed their checks."""


@pytest.fixture
def no_work(monkeypatch):
    """Replace the branch's set-up (the first orbit: the work) by a recorder of the parameter scale."""
    seen = []

    def family(self, family, p0, guess, steps, symmetric, eps, p_scale):
        seen.append(p_scale)
        raise Reached

    monkeypatch.setattr(_continuation._Family, "__init__", family)
    return seen


def _expected_error(p1, ds, max_points, ds_min=1e-4, ds_max=0.2):
    """Which option an independent reading of the rules refuses first (None: all valid)."""
    real = lambda x: isinstance(x, (int, float)) and not isinstance(x, bool) and math.isfinite(x)  # noqa: E731
    # the relay family takes a hysteresis of 0 or in [1e-50, 1e50] (chatter_gym.validation.SCALE_RANGE)
    if not real(p1) or p1 == B0 or p1 < 0 or (p1 != 0 and not 1e-50 <= p1 <= 1e50):
        return "p1"
    if not real(ds) or not ds >= ds_min:
        return "ds"
    if isinstance(max_points, bool) or not isinstance(max_points, int) or max_points < 2:
        return "max_points"
    return None


NUMBERS = st.one_of(st.floats(allow_nan=True, allow_infinity=True), st.integers(-10, 10), st.booleans(),
                    st.sampled_from([0.0, -0.0, 1e-5, 1e-4, 0.05, -0.05, 1e300, "1.6", None]))


@settings(max_examples=300, deadline=None, derandomize=True,
          suppress_health_check=[HealthCheck.function_scoped_fixture])  # the patch is the same every example
@given(p1=NUMBERS, ds=NUMBERS, max_points=st.one_of(st.integers(-5, 5), st.floats(-2, 300), st.booleans(),
                                                      st.just(200), st.just("10")))
def test_options_are_refused_by_name_before_any_work(monkeypatch, p1, ds, max_points):
    seen = []

    def family(self, *args):
        seen.append(args)
        raise Reached

    monkeypatch.setattr(_continuation._Family, "__init__", family)
    bad = _expected_error(p1, ds, max_points)
    if bad is None:
        with pytest.raises(Reached):
            continuation(RELAY_FAMILY, B0, p1, name="hysteresis", ds=ds, max_points=max_points)
        assert len(seen) == 1
    else:
        with pytest.raises(ValueError) as e:
            continuation(RELAY_FAMILY, B0, p1, name="hysteresis", ds=ds, max_points=max_points)
        assert str(e.value).startswith(bad + " "), str(e.value)
        assert {"p1": "orbit --to", "ds": "orbit --ds", "max_points": "orbit --max-points"}[bad] in str(e.value)
        assert seen == []  # refused before the first orbit is computed


@pytest.mark.parametrize("kwargs, words", [
    ({"p1": math.nan}, "p1 (the end value of the parameter; orbit --to) must be a finite real number, got nan"),
    ({"p1": math.inf}, "must be a finite real number, got inf"),
    ({"p1": B0}, "must differ from the start value hysteresis = 1.2"),
    ({"p1": -0.5}, "= -0.5 is outside the family of hysteresis: hysteresis must be finite and >= 0"),
    ({"ds": 0.0}, "ds (the first arclength step; orbit --ds) must be >= ds_min = 0.0001 (and > 0), got 0.0"),
    ({"ds": -0.05}, "must be >= ds_min = 0.0001"),
    ({"ds": 1e-3, "ds_min": 1e-2}, "must be >= ds_min = 0.01"),
    ({"ds_min": 0.0}, "ds_min must be finite and > 0"),
    ({"ds_min": 0.5, "ds_max": 0.2}, "ds_min must be <= ds_max"),
    ({"ds_max": math.nan}, "ds_max must be a finite real number"),
    ({"max_points": 0}, "max_points (the most branch points; orbit --max-points) must be an integer >= 2, got 0"),
    ({"max_points": -1}, "must be an integer >= 2, got -1"),
    ({"max_points": 1}, "must be an integer >= 2, got 1"),
    ({"max_points": 10.0}, "must be an integer >= 2, got 10.0"),
    ({"steps": 8}, "steps (RK4 steps per shooting interval) must be an integer >= 16"),
    ({"fd_step": 0.5}, "fd_step must be in (0, 0.01]"),
    ({"fd_step": 0.0}, "fd_step must be finite and > 0"),
    ({"symmetric": "yes"}, "symmetric must be None, True or False"),
    ({"name": ""}, "name must be a non-empty text"),
])
def test_each_bad_option_is_named(no_work, kwargs, words):
    kw = {"p1": 1.6, **kwargs}
    with pytest.raises(ValueError) as e:
        continuation(RELAY_FAMILY, B0, kw.pop("p1"), **{"name": "hysteresis", **kw})
    assert words in str(e.value), str(e.value)
    assert no_work == []


@pytest.mark.parametrize("p1", [0.0, -1e-3, -1.0])
def test_a_mu_target_at_or_below_zero_is_refused(no_work, p1):
    # G16: `--continue mu --to 0` ran to mu = 3.7e-5 and blamed a grazing orbit
    with pytest.raises(ValueError, match=r"outside the family of mu: mu must be finite and > 0"):
        continuation(MU_FAMILY, MU0, p1, name="mu")
    with pytest.raises(Reached):
        continuation(MU_FAMILY, MU0, 1e-3, name="mu")  # a positive target passes


@settings(max_examples=300, deadline=None, derandomize=True)
@given(p0=st.floats(-1e6, 1e6), p1=st.floats(-1e12, 1e12))
def test_the_parameter_scale_is_bounded_whatever_the_target(p0, p1):
    if p0 == p1:
        return
    s = parameter_scale(p0, p1)
    floor = max(abs(p0), 1e-3)
    assert floor <= s <= max(floor, 10 * max(abs(p0), 0.1))
    # a target within 200 max(|p0|, 0.1) keeps the interval's scale (0.01 -> 0.8 does not crawl)
    if abs(p1 - p0) <= 200 * max(abs(p0), 0.1):
        assert s == pytest.approx(max(abs(p0), abs(p1 - p0) / 20, 1e-3), rel=1e-15)
    # and farther targets never make it larger than the first that reaches the cap
    assert s <= parameter_scale(p0, p0 + 1e15)


def test_the_cli_refuses_the_probes_inputs(capsys):
    base = ["orbit", "--json", "--plant-num", "1", "--plant-den", "1,2.4,2.8,2.4,1", "--controller", "fosmc",
            "--hysteresis", "1.2", "--continue", "hysteresis"]
    for extra, words in ((["--to", "nan"], "orbit --to"), (["--to", "3", "--max-points", "0"], "orbit --max-points"),
                         (["--to", "3", "--max-points", "-1"], "orbit --max-points"),
                         (["--to", "3", "--ds", "0"], "orbit --ds"), (["--to", "3", "--ds", "-0.05"], "orbit --ds")):
        assert main(base + extra) == 2, extra
        err = capsys.readouterr().err
        assert "error:" in err and words in err, (extra, err)
    mu = ["orbit", "--json", "--mu", "0.01", "--controller", "fosmc", "--hysteresis", "1e-4", "--continue", "mu"]
    assert main(mu + ["--to", "0"]) == 2
    assert "mu must be finite and > 0" in capsys.readouterr().err


@pytest.fixture(scope="module")
def near_fold():
    br = continuation(RELAY_FAMILY, B0, 1.6, name="hysteresis", steps=256)
    (fold,) = br.bifurcations
    assert fold.kind == "fold" and fold.parameter == pytest.approx(B_STAR, abs=2e-6)
    return fold.parameter


@settings(max_examples=8, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(p1=st.one_of(st.sampled_from([3.0, 1e6]), st.floats(1.5, 1e15)))
def test_a_far_target_finds_the_fold_a_near_one_finds(near_fold, p1):
    # G16: --to 1e6 gave a one-point branch ("corrector failed at the smallest step"): its first step
    # was ds * (1e6 / 20) in the hysteresis, far beyond the fold at 1.4448, and halving never got back
    br = continuation(RELAY_FAMILY, B0, p1, name="hysteresis", steps=256)
    folds = [b for b in br.bifurcations if b.kind == "fold"]
    assert len(folds) == 1 and folds[0].parameter == pytest.approx(near_fold, rel=1e-9), (br.reason, br.bifurcations)
    assert len(br.parameter) > 10 and br.parameter.max() < B_STAR


def test_valid_options_come_back_as_numbers():
    import numpy as np

    got = check_continuation_options(RELAY_FAMILY, np.float64(B0), 3, name="hysteresis", ds=1, max_points=np.int64(5),
                                     steps=np.int32(64))
    assert got == (1.2, 3.0, 1.0, 0.2, 1e-4, 5, 64, 1e-5)
    assert [type(x) for x in got] == [float, float, float, float, float, int, int, float]


def test_a_family_that_is_not_a_function_is_named():
    """parameter_family returns (family, value): passing the pair gave "'tuple' object is not callable"
    from inside the continuation."""
    pair = parameter_family(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0, hysteresis=0.01), "hysteresis")
    with pytest.raises(TypeError, match="family must be a function p -> \\(loop, controller\\)"):
        continuation(pair, 0.01, 0.02)
