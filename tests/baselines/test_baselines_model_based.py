"""The designs for the env's own reward: sta_hb_reward, hb_reward_rule, hb_identify, oracle_table."""

import math

import gymnasium as gym
import numpy as np
import pytest

import chatter_gym  # noqa: F401  (registers the env ids)
from baselines import OracleBudget
from baselines import table as table_mod
from baselines.identify import HbIdentifyPolicy
from baselines.model_based import HbRewardRulePolicy
from baselines.table import OracleTablePolicy, table_conditions
from chatter_gym.hb import design_sta, hb_predicted_reward, sta_hb_reward_c1
from chatter_gym.hb.identify import estimate_mu
from chatter_gym.params import FirstOrderSMC, SuperTwisting

CHEAP = OracleBudget(grid=2, fosmc_grid=2, maxfev=0, fosmc_maxfev=0, finalists=1)
SMALL = {"c2_range": [1.1, 8.0], "m_range": [1.1, 8.0], "mu_range": [1e-3, 1e-2], "Omega_range": [1.0, 10.0],
         "max_episode_steps": 2}


@pytest.mark.parametrize("w", [(1.0, 1.0), (1.0, 0.5), (0.3, 1.0)])
def test_sta_hb_reward_is_the_maximiser_of_the_predicted_reward_on_a_dense_scan(w):
    c1 = sta_hb_reward_c1(*w)
    scan = np.exp(np.linspace(math.log(0.5), math.log(8.0), 20001))
    r = np.array([hb_predicted_reward(SuperTwisting(c, 1.1), 1.0, 1.0, *w) for c in scan])
    assert abs(math.log(c1 / scan[np.argmax(r)])) <= np.log(16) / 20000 * 1.01  # within one scan step
    assert hb_predicted_reward(SuperTwisting(c1, 1.1), 1.0, 1.0, *w) >= r.max() - 1e-12
    # condition-independent on 000's loop: the same c1 is optimal at another mu, Delta
    other = [hb_predicted_reward(SuperTwisting(c * math.sqrt(30.0), 33.0), 0.02, 30.0, *w) for c in (c1 * 0.99, c1,
                                                                                                    c1 * 1.01)]
    assert other[1] >= max(other)


def test_sta_hb_reward_reduces_to_the_paper_designs_for_one_objective():
    # two closed forms (eqs. 20, 23 against the reward's stationary point): rounding apart
    assert sta_hb_reward_c1(1.0, 0.0) == pytest.approx(design_sta(1.0, objective="amplitude").k1_coefficient, rel=1e-14)
    assert sta_hb_reward_c1(0.0, 1.0) == pytest.approx(design_sta(1.0, objective="power").k1_coefficient, rel=1e-14)
    assert 1.70 < sta_hb_reward_c1(1.0, 1.0) < 1.80  # between the two: 1.737 for -ln A - ln P


def test_sta_hb_reward_c1_is_clipped_into_the_box_and_refuses_bad_weights():
    assert sta_hb_reward_c1(1.0, 1.0, c1_range=(0.5, 1.5)) == 1.5
    assert sta_hb_reward_c1(1.0, 1.0, c1_range=(2.0, 8.0)) == 2.0
    with pytest.raises(ValueError, match="must not both be 0"):
        sta_hb_reward_c1(0.0, 0.0)
    with pytest.raises(ValueError, match="w_power"):
        sta_hb_reward_c1(1.0, -1.0)
    with pytest.raises(ValueError, match="c1_range"):
        sta_hb_reward_c1(1.0, 1.0, c1_range=(2.0, 1.0))


def test_hb_reward_rule_switches_family_at_its_mu_star():
    rule = HbRewardRulePolicy(env_kwargs={"c2_range": [1.1, 8.0], "m_range": [1.1, 8.0]})
    ms = rule.mu_star(1.0, 1.0)
    assert rule.mu_star(2.0, 10.0) == pytest.approx(ms * 2.0 / 10.0, rel=1e-6)  # scales as delta / Delta
    r = rule.predicted_rewards(ms, 1.0, 1.0)
    assert r["sta"] == pytest.approx(r["fosmc"], abs=1e-9)
    assert isinstance(rule.gains(ms * 0.99, 1.0, 1.0), SuperTwisting)
    assert isinstance(rule.gains(ms * 1.01, 1.0, 1.0), FirstOrderSMC)
    assert rule.for_condition({"mu": ms * 1.01, "Omega": 1.0}).controller == "fosmc"
    assert rule.for_condition({"mu": ms * 0.99, "Omega": 1.0}).controller == "sta"


@pytest.mark.parametrize("mu, Omega", [(1e-3, 10.0), (0.03, 3.0), (5e-4, 300.0)])
def test_hb_identify_recovers_mu_within_one_percent_in_nominal_conditions(mu, Omega):
    env = gym.make("ChatteringMeasured-v0", disturbance_scale=0.0, drift=0.0)
    pol = HbIdentifyPolicy(env_kwargs={"disturbance_scale": 0.0})
    obs, _ = env.reset(seed=0, options={"mu": mu, "alpha": 1.0, "Omega": Omega})
    pol.predict(obs)  # after the warm-up under the classical STA
    assert pol.last_estimates[0] == pytest.approx(mu, rel=0.01)
    base = env.unwrapped
    for g in (FirstOrderSMC(1.1), SuperTwisting(1.75 * math.sqrt(Omega), 1.1 * Omega)):
        obs, *_ = env.step(base.gains_to_action(g))
        pol.predict(obs)
        assert pol.last_estimates[0] == pytest.approx(mu, rel=0.01), g
    # the decoded bounds are the designer's
    m = pol.decode(np.atleast_2d(obs))
    assert m["delta"][0] == pytest.approx(1.0, rel=1e-5) and m["Delta"][0] == pytest.approx(Omega, rel=1e-5)


def test_estimate_mu_falls_back_to_the_amplitude():
    sta = SuperTwisting(2.0, 1.1)
    assert estimate_mu(sta, 0.0, 1e-4 * sta.k1) is not None
    assert estimate_mu(FirstOrderSMC(1.0), 0.0, 2 * 0.01 / math.pi) == pytest.approx(0.01)
    assert estimate_mu(FirstOrderSMC(1.0), 0.0, 0.0) is None


def test_oracle_table_is_exact_at_its_grid_points(tmp_path):
    table = OracleTablePolicy(SMALL, budget=CHEAP, cache_dir=tmp_path)
    assert len(table.conditions) == 16
    xs = [c["mu"] * c["Omega"] for c in table.conditions]
    assert np.all(np.diff(np.log(xs)) > 0) and xs[0] >= 1e-3 and xs[-1] <= 0.1  # inside the ranges
    for c, e in zip(table.conditions, table.entries):
        assert 1e-3 <= c["mu"] <= 1e-2 and 1.0 <= c["Omega"] <= 10.0
        p = table.for_condition({"mu": c["mu"] * 2.0, "alpha": 1.0, "Omega": c["Omega"] / 2.0})
        assert p.controller == e["controller"]
        np.testing.assert_allclose(p.action, e["action"], atol=1e-6)
    # between two grid points of one family: between their actions
    fam, a = table.family_action(math.sqrt(xs[3] * xs[4]))
    if table.entries[3]["controller"] == table.entries[4]["controller"] == fam:
        lo = np.minimum(table.entries[3]["action"], table.entries[4]["action"])
        hi = np.maximum(table.entries[3]["action"], table.entries[4]["action"])
        assert np.all(a >= lo - 1e-9) and np.all(a <= hi + 1e-9)
    with pytest.raises(ValueError, match="n_points"):
        table_conditions((1e-3, 1e-2), (1.0, 10.0), n_points=1)



def test_oracle_table_says_what_it_searches(tmp_path, monkeypatch, capsys):
    def fake(key, payload):
        return {"key": key, **payload, "controller": "sta", "action": [0.0, 0.0], "reward": 0.0, "c1": 1.5,
                "c2": 1.1, "m": None, "baseline_rewards": {}, "n_evaluations": 1, "seconds": 0.0}  # ORACLE_SCHEMA

    monkeypatch.setattr(table_mod, "compute_oracle", fake)
    OracleTablePolicy(SMALL, n_points=2, budget=CHEAP, cache_dir=tmp_path)
    assert capsys.readouterr().err == ""  # progress off by default
    OracleTablePolicy(SMALL, n_points=3, budget=CHEAP, cache_dir=tmp_path, progress=True)
    err = capsys.readouterr().err
    # the 3-point grid shares its two end points with the 2-point one: one search left
    assert "[oracle_table] searching the best constant gains on 1 of 3 training conditions of the table" in err
    assert str(tmp_path) in err and "oracle_table: 100%" in err and "1/1" in err  # the bar, on stderr
    OracleTablePolicy(SMALL, n_points=3, budget=CHEAP, cache_dir=tmp_path, progress=True)
    assert capsys.readouterr().err == ""  # all cached: nothing said

class _Pinned(gym.Wrapper):
    def reset(self, **kwargs):
        return self.env.reset(seed=kwargs.get("seed"), options={"mu": 0.005, "alpha": 1.0, "Omega": 10.0})


def test_oracle_table_and_hb_identify_pass_sb3_evaluate_policy(tmp_path):
    from stable_baselines3.common.evaluation import evaluate_policy
    from stable_baselines3.common.monitor import Monitor

    table = OracleTablePolicy(SMALL, budget=CHEAP, cache_dir=tmp_path)
    kw = {k: v for k, v in SMALL.items() if k != "max_episode_steps"}
    env = Monitor(_Pinned(gym.make("Chattering-v0", controller="hybrid", max_episode_steps=3, **kw)))
    mean, _ = evaluate_policy(table, env, n_eval_episodes=1, deterministic=True)
    assert math.isfinite(mean)
    ident = HbIdentifyPolicy()
    env = Monitor(_Pinned(gym.make("ChatteringMeasured-v0", max_episode_steps=3)))
    mean, _ = evaluate_policy(ident, env, n_eval_episodes=1, deterministic=True)
    assert math.isfinite(mean)
