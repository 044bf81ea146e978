"""Setting B (unknown actuator): the registered env, and a tiny end-to-end train + compare."""

import math

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("stable_baselines3")

import chatter_gym  # noqa: E402, F401
from chatter_gym.envs import unsquash_log  # noqa: E402


def test_measured_env_id_observes_measurements_action_and_bounds_only():
    env = gym.make("ChatteringMeasured-v0")
    spec_kw = gym.spec("ChatteringMeasured-v0").kwargs
    assert spec_kw["observation"] == "measured" and spec_kw["drift"] > 0 and env.spec.max_episode_steps >= 40
    obs, info = env.reset(seed=3, options={"mu": 0.01, "alpha": 2.0, "Omega": 5.0})
    assert obs.shape == (3 + 4 + 2,)
    assert unsquash_log(obs[-2], "delta") == pytest.approx(2.0, rel=1e-5)
    assert unsquash_log(obs[-1], "Delta") == pytest.approx(10.0, rel=1e-5)
    mus = [info["mu"]]
    for _ in range(5):
        obs, r, _, _, info = env.step(env.action_space.sample())
        mus.append(info["mu"])
        assert np.all(np.isfinite(obs)) and math.isfinite(r)
    assert len(set(mus)) > 1  # mu drifts within the episode
    # the bounds follow the drifting condition
    assert unsquash_log(obs[-1], "Delta") == pytest.approx(info["Delta"], rel=1e-4)


@pytest.mark.parametrize("env_id", ["ChatteringMeasured-v0", "ChatteringMeasuredResidual-v0"])
def test_setting_b_end_to_end_tiny(tmp_path, env_id):
    from agents.compare import compare
    from agents.training import train
    from baselines import OracleBudget

    run = tmp_path / "b"
    train(env_id, preset="tiny", timesteps=128, n_envs=2, seed=0, out_dir=run, eval_freq=0,
          hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "checkpoint_freq": 0,
                       "max_episode_steps": 4, "compare_episode_steps": 3})
    conds = [{"set": "between", "mu": 0.003, "alpha": 1.0, "Omega": 4.0},
             {"set": "between", "mu": 0.06, "alpha": 1.0, "Omega": 30.0}]
    budget = OracleBudget(grid=2, fosmc_grid=2, maxfev=0, fosmc_maxfev=0, finalists=1)
    for drift in (None, 0.0):
        rep = compare(run, conditions=conds, out_dir=tmp_path / f"cmp{drift}", cache_dir=tmp_path / "oc",
                      oracle_kwargs={"budget": budget}, plot=False, drift=drift)
        s = rep["summary"]
        assert rep["env_kwargs"]["observation"] == "measured"
        assert (rep["env_kwargs"]["drift"] > 0) == (drift is None)
        for k in ("fraction_at_least_hb_identify", "fraction_at_least_hb_reward_rule", "oracle_share_over_hb_reward_rule"):
            assert k in s
        assert 0.0 <= s["fraction_at_least_hb_identify"] <= 1.0
        for row in rep["conditions"]:
            p = row["policies"]
            assert {"learned", "hb_identify", "hb_reward_rule", "mu_star_rule", "oracle"} <= set(p)
            assert all(math.isfinite(r["reward"]) for r in p.values())


def test_hybrid_protocol_applies_to_the_measured_env_with_drift():
    """Setting B under protocol="hybrid": a FOSMC design is scored in the measured, drifting hybrid env
    after its STA warm-up, lifted exactly (the same rewards as the hybrid action run by hand), and
    the policies that act in the hybrid env already (hb_identify, the tracking rules) are unchanged."""
    from agents.compare import TrackingRule
    from baselines import evaluate_policies, make_baselines
    from baselines.identify import HbIdentifyPolicy
    from baselines.rollout import episode_rewards, run_episodes
    from chatter_gym.envs.registration import MEASURED_ENV_KWARGS

    kw = {**MEASURED_ENV_KWARGS, "max_episode_steps": 4}
    full = {**kw, "observation": "full"}
    base = make_baselines(full, oracle=False)
    pols = {"fosmc": base["fosmc"], "sta_classical": base["sta_classical"], "hb_identify": HbIdentifyPolicy(env_kwargs=kw),
            "hb_reward_rule": TrackingRule(base["hb_reward_rule"])}
    cond = [{"mu": 0.06, "alpha": 1.0, "Omega": 300.0}]  # mu*Omega = 18: FOSMC's warm-up matters there
    fam = {r["policy"]: r for r in evaluate_policies(pols, cond, env_kwargs=kw, seed=3, protocol="family")}
    hyb = {r["policy"]: r for r in evaluate_policies(pols, cond, env_kwargs=kw, seed=3, protocol="hybrid")}
    a_m = float(base["fosmc"].predict(np.zeros(3))[0][0])
    steps = run_episodes(lambda obs: np.array([[-1.0, 0.0, 0.0, a_m]], np.float32), cond[0], controller="hybrid",
                         env_kwargs=kw, seeds=[3])
    assert len(set(steps["delta"][:, 0]) | set(steps["Delta"][:, 0])) > 2  # the condition drifts
    assert hyb["fosmc"]["reward"] == float(episode_rewards(steps)[0])
    assert hyb["fosmc"]["reward"] != pytest.approx(fam["fosmc"]["reward"], abs=1e-3)  # the warm-up differs
    for name in ("sta_classical", "hb_identify", "hb_reward_rule"):  # the same env and warm-up under both
        assert hyb[name]["reward"] == fam[name]["reward"]
