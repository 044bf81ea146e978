"""Baselines: paper 000's design rules against the HB module, actions through the env, SB3 interface."""

import math

import gymnasium as gym
import numpy as np
import pytest

import chatter_gym  # noqa: F401  (registers Chattering-v0)
from baselines import BASELINE_NAMES, MuStarRulePolicy, OracleBudget, StaPolicy, make_baselines
from chatter_gym.designs import HB_AMPLITUDE_C1, HB_POWER_C1, K2_FACTOR, LEVANT_C1, M_FACTOR
from chatter_gym.envs import ENV_ID
from chatter_gym.hb import critical_mu, design_sta
from chatter_gym.params import FirstOrderSMC, SuperTwisting

CHEAP = OracleBudget(grid=2, fosmc_grid=2, maxfev=0, fosmc_maxfev=0, finalists=1)


def test_paper_coefficients_are_the_hb_designs_rounded_to_three_digits():
    for constant in ("exact", "paper"):
        assert round(design_sta(1.0, objective="amplitude", constant=constant).k1_coefficient, 3) == HB_AMPLITUDE_C1
        assert round(design_sta(1.0, objective="power", constant=constant).k1_coefficient, 3) == HB_POWER_C1
    # Levant's classical pair and eq. (3) are the params module's definitions too
    assert SuperTwisting.classical(4.0) == SuperTwisting(LEVANT_C1 * 2.0, K2_FACTOR * 4.0)
    assert FirstOrderSMC.classical(2.0).M == pytest.approx(M_FACTOR * 2.0)


@pytest.mark.parametrize("objective, printed", [("amplitude", 0.125), ("power", 0.1924)])
def test_mu_star_of_the_rule_is_critical_mu_and_the_printed_value(objective, printed):
    rule = MuStarRulePolicy(objective=objective)
    d = design_sta(1.0, objective=objective, delta=1.0)
    exact = d.mu_star_amplitude if objective == "amplitude" else d.mu_star_power
    assert rule.mu_star(1.0, 1.0) == pytest.approx(exact, rel=2e-3)  # rounded k1 vs exact optimum
    assert rule.mu_star(1.0, 1.0) == pytest.approx(printed, abs=1e-4)  # eqs. (27), (30); 0.19245 printed truncated
    # mu* scales as delta / Delta (eq. 32)
    assert rule.mu_star(2.0, 10.0) == pytest.approx(rule.mu_star(1.0, 1.0) * 2.0 / 10.0, rel=1e-9)
    assert rule.mu_star(1.0, 1.0) == critical_mu(1.1, rule.c1, 1.1, objective)


@pytest.mark.parametrize("name, family, gains", [
    ("sta_classical", "sta", lambda d, D: SuperTwisting(1.5 * math.sqrt(D), 1.1 * D)),
    ("sta_hb_amplitude", "sta", lambda d, D: SuperTwisting(2.127 * math.sqrt(D), 1.1 * D)),
    ("sta_hb_power", "sta", lambda d, D: SuperTwisting(1.504 * math.sqrt(D), 1.1 * D)),
    ("fosmc", "fosmc", lambda d, D: FirstOrderSMC(1.1 * d)),
])
def test_constant_baselines_apply_their_gains_through_the_env(name, family, gains):
    pol = make_baselines(oracle=False)[name]
    assert pol.name == name and pol.controller == family
    env = gym.make("Chattering-v0", controller=family)
    obs, info = env.reset(seed=3, options={"mu": 0.02, "alpha": 1.7, "Omega": 30.0})
    act, state = pol.predict(obs)
    assert act.shape == env.action_space.shape and act.dtype == np.float32 and state is None
    want, got = gains(1.7, 1.7 * 30.0), env.unwrapped.action_to_gains(act)
    assert type(got) is type(want)
    for k in ("k1", "k2") if family == "sta" else ("M",):
        assert getattr(got, k) == pytest.approx(getattr(want, k), rel=1e-5)
    _, _, _, _, info = env.step(act)
    if family == "sta":
        assert info["k1"] == pytest.approx(want.k1, rel=1e-5) and info["k2"] == pytest.approx(want.k2, rel=1e-5)
    else:
        assert info["M"] == pytest.approx(want.M, rel=1e-5)


def test_mu_star_rule_switches_at_mu_star_from_a_full_observation_batch():
    rule = make_baselines(oracle=False)["mu_star_rule"]
    venv = gym.make_vec("Chattering-v0", num_envs=2, controller="hybrid")
    mus = 0.125 / 10.0 * np.array([0.8, 1.25])  # below and above mu* = 0.125 delta / Delta
    obs = np.stack([venv.unwrapped.reset(seed=0, options={"mu": m, "alpha": 1.0, "Omega": 10.0})[0][0] for m in mus])
    act, _ = rule.predict(obs)
    assert act.shape == (2, 4)
    assert act[0, 0] >= 0 and act[1, 0] < 0  # STA below mu*, FOSMC above
    assert rule.for_condition({"mu": mus[0], "Omega": 10.0}).controller == "sta"
    assert rule.for_condition({"mu": mus[1], "Omega": 10.0}).controller == "fosmc"


def test_measured_observations_need_conditions_only_where_the_rule_depends_on_them():
    b = make_baselines({"observation": "measured"}, oracle=False)
    env = gym.make("Chattering-v0", controller="hybrid", observation="measured")
    obs, _ = env.reset(seed=0, options={"mu": 0.05, "Omega": 10.0})
    with pytest.raises(ValueError, match="set_conditions"):
        b["mu_star_rule"].predict(obs)
    b["mu_star_rule"].set_conditions({"mu": 0.05, "Omega": 10.0})
    assert b["mu_star_rule"].predict(obs)[0][0] < 0  # mu > mu* = 0.0125: FOSMC
    sta_obs = np.zeros((4, 7), np.float32)  # the sta family's measured obs: 3 + 2 + 2 entries
    assert b["sta_classical"].predict(sta_obs)[0].shape == (4, 2)


def test_invalid_arguments_raise_value_errors_naming_them():
    with pytest.raises(ValueError, match="c1"):
        StaPolicy("x", -1.0)
    with pytest.raises(ValueError, match="objective"):
        MuStarRulePolicy(objective="energy")
    with pytest.raises(ValueError, match="grid"):
        OracleBudget(grid=1)
    with pytest.raises(ValueError, match="conditions"):
        make_baselines(oracle=False)["mu_star_rule"].set_conditions([{"Omega": 1.0}])


PINNED = {"mu": 0.01, "alpha": 1.0, "Omega": 10.0}


class _Pinned(gym.Wrapper):
    """SB3's evaluate_policy resets without options or seed: pin the condition and the seed here."""

    def reset(self, **kwargs):
        return self.env.reset(seed=0, options=PINNED)


@pytest.mark.parametrize("name", BASELINE_NAMES)
def test_every_baseline_passes_through_sb3_evaluate_policy(name, tmp_path):
    from stable_baselines3.common.evaluation import evaluate_policy

    pol = make_baselines(cache_dir=tmp_path, budget=CHEAP)[name]
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(_Pinned(gym.make(ENV_ID, controller=pol.controller)))
    mean, std = evaluate_policy(pol, env, n_eval_episodes=2, deterministic=True)
    # the same episode by hand: SB3's loop sees exactly the policy's actions and the env's rewards
    own = gym.make(ENV_ID, controller=pol.controller)
    obs, _ = own.reset(seed=0, options=PINNED)
    total, done = 0.0, False
    while not done:
        obs, r, term, trunc, _ = own.step(pol.predict(obs, deterministic=True)[0])
        total, done = total + r, term or trunc
    assert mean == pytest.approx(total, abs=1e-6) and std == 0.0  # Monitor rounds returns to 6 digits
