"""Inputs at the limits: conditions out of scale, decisions too costly to simulate, options of the
wrong type, and a drifting decision that stays finite."""

import warnings

import gymnasium as gym
import numpy as np
import pytest

import chatter_gym  # noqa: F401
from chatter_gym.envs import core


@pytest.mark.parametrize("options, name", [({"mu": 1e-300}, "mu"), ({"mu": 1e-200}, "mu"), ({"alpha": 1e-200}, "alpha"),
                                           ({"alpha": 1e-150}, "alpha"), ({"Omega": 1e-150}, "Omega")])
def test_pinned_extreme_conditions_are_refused_not_nan(options, name):
    env = gym.make("Chattering-v0")
    with pytest.raises(ValueError, match=name):
        env.reset(seed=0, options=options)


@pytest.mark.parametrize("kwargs, name", [({"mu_range": (1e-300, 1e-300)}, "mu_range"),
                                          ({"Omega_range": (1e-300, 1e-300)}, "Omega_range"),
                                          ({"Omega_range": (1e300, 1e300)}, "Omega_range")])
def test_extreme_ranges_are_refused_at_construction(kwargs, name):
    with pytest.raises(ValueError, match=name):
        gym.make("Chattering-v0", **kwargs)


def test_smallest_in_scale_conditions_give_finite_rewards():
    env = gym.make("Chattering-v0")
    for options in ({"mu": 1e-50}, {"alpha": 1e-40}):
        env.reset(seed=0, options=options)
        _, r, *_ = env.step(env.action_space.sample())
        assert np.isfinite(r)


@pytest.mark.parametrize("options", [{"Omega": 1e50}, {"mu": 1e50}])
def test_step_count_overflow_is_an_error_at_reset(options):
    env = gym.make("Chattering-v0")
    env.reset(seed=0)  # (Gymnasium's passive checker cannot recover from a first reset that raises)
    with pytest.raises(ValueError, match="kernel steps"):
        env.reset(seed=0, options=options)
    env.reset(seed=0)  # the env is still usable after the refused reset
    _, r, *_ = env.step(env.action_space.sample())
    assert np.isfinite(r)


def test_costly_decisions_warn_once_and_absurd_ones_are_refused(monkeypatch):
    monkeypatch.setattr(core, "WARN_STEPS_PER_DECISION", 100)  # so that the test itself stays cheap
    env = gym.make("Chattering-v0")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        env.reset(seed=0)
        env.reset(seed=1)
    cost = [w for w in caught if "kernel steps" in str(w.message)]
    assert len(cost) == 1 and "shown once" in str(cost[0].message)
    with pytest.raises(ValueError, match=r"periods=10000000"):
        gym.make("Chattering-v0", periods=10**7).reset(seed=0)
    with pytest.raises(ValueError, match="Omega=1e\\+08"):
        gym.make("Chattering-v0").reset(seed=0, options={"Omega": 1e8})


@pytest.mark.parametrize("options", ["mu", ["mu"], 1.0])
def test_options_of_the_wrong_type_are_value_errors(options):
    env = gym.make("Chattering-v0")
    with pytest.raises(ValueError, match="options must be a dict"):
        env.reset(seed=0, options=options)


def test_drifting_sta_decision_is_not_numerical_garbage():
    # seed 0 at mu = 3e-3, Omega = 0.5: the drift moves mu to 3.2e-3 and replaces the loop (state mapped
    # with sigma, sigma', sigma'' continuous), then STA k1 = 1.80, k2 = 0.557 = 1.1 Delta runs 16 periods.
    # HB and the decision re-run at dt/4 or dt/8 give sup|sigma| = 2.67e-5 at 229 rad/s.
    env = gym.make_vec("ChatteringMeasured-v0", num_envs=1)
    env.reset(seed=[0], options={"mu": 3e-3, "Omega": 0.5, "alpha": 1.0})
    _, reward, _, _, info = env.step(np.array([[1.0, 0.169, -1.0, -0.262]], dtype=np.float32))
    env.close()
    assert info["amplitude"][0] < 1e-3 and info["frequency"][0] < 1e4 and reward[0] > 0
