"""``critic_phase``: the disturbance phase appended for a critic; nothing else about the env changes."""

import math

import gymnasium as gym
import numpy as np
import pytest

import chatter_gym  # noqa: F401 - registers the ids
from baselines.model_based import HbRewardRulePolicy
from chatter_gym.envs import ChatteringVectorEnv

COND = {"mu": 1e-3, "alpha": 1.3, "Omega": 0.7, "phase": 2.5}


def _rollout(env, actions, seed, options):
    obs, _ = env.reset(seed=seed, options=options)
    out = [(obs, None, None)]
    for a in actions:
        obs, r, term, trunc, info = env.step(a)
        out.append((obs, r, info))
    return out


@pytest.mark.parametrize("env_id", ["ChatteringResidual-v0", "Chattering-v0", "ChatteringMeasured-v0"])
def test_critic_phase_only_appends_the_phase(env_id):
    rng = np.random.default_rng(4)
    plain, priv = gym.make(env_id), gym.make(env_id, critic_phase=True)
    assert priv.observation_space.shape == (plain.observation_space.shape[0] + 2,)
    actions = rng.uniform(-1, 1, (4,) + plain.action_space.shape).astype(np.float32)
    for seed, options in ((0, COND), (7, None)):
        a, b = _rollout(plain, actions, seed, options), _rollout(priv, actions, seed, options)
        for (oa, ra, ia), (ob, rb, ib) in zip(a, b):
            np.testing.assert_array_equal(ob[:-2], oa)  # the policy's entries, bit for bit
            assert ra == rb and (ia is None or ia["t"] == ib["t"])
            assert priv.observation_space.contains(ob)
        u = priv.unwrapped._core
        phi = u.Omega[0] * u.batch.t[0] + u.phase[0]  # F = alpha sin(Omega t + phase) where the next interval starts
        np.testing.assert_allclose(b[-1][0][-2:], [math.sin(phi), math.cos(phi)], atol=1e-6)


def test_critic_phase_is_the_pinned_phase_advanced_by_omega_t():
    env = gym.make("ChatteringResidual-v0", critic_phase=True)
    obs, _ = env.reset(seed=1, options=COND)
    obs, *_, info = env.step(np.zeros(4, dtype=np.float32))
    phi = COND["Omega"] * info["t"] + COND["phase"]
    np.testing.assert_allclose(obs[-2:], [math.sin(phi), math.cos(phi)], atol=1e-6)


def test_vector_env_matches_the_single_env_with_critic_phase():
    venv = ChatteringVectorEnv(3, controller="hybrid", actions="residual", critic_phase=True)
    obs, _ = venv.reset(seed=5)
    single = gym.make("Chattering-v0", controller="hybrid", actions="residual", critic_phase=True)
    for i in range(3):
        o, _ = single.reset(seed=5 + i)
        np.testing.assert_array_equal(o, obs[i])


def test_rules_read_the_condition_past_the_phase_entries():
    kw = {"controller": "hybrid", "actions": "residual", "critic_phase": True}
    env = gym.make("Chattering-v0", **kw)
    obs, _ = env.reset(seed=0, options=COND)
    a_priv = HbRewardRulePolicy(env_kwargs=kw).predict(obs)[0]
    a_plain = HbRewardRulePolicy(env_kwargs={"controller": "hybrid", "actions": "residual"}).predict(obs[:3])[0]
    np.testing.assert_array_equal(a_priv, a_plain)


@pytest.mark.parametrize("bad", ["yes", 1, None])
def test_critic_phase_must_be_a_bool(bad):
    with pytest.raises(ValueError, match="critic_phase"):
        gym.make("Chattering-v0", critic_phase=bad)


@pytest.mark.parametrize("actions, observation", [("residual", "full"), ("absolute", "measured")])
def test_checkers_pass_and_pickle_round_trips_with_critic_phase(actions, observation):
    import pickle
    import warnings

    from gymnasium.utils.env_checker import check_env as gym_check
    from stable_baselines3.common.env_checker import check_env as sb3_check

    from chatter_gym.envs import ChatteringEnv

    kw = {"controller": "hybrid", "actions": actions, "observation": observation, "critic_phase": True}
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym_check(ChatteringEnv(**kw), skip_render_check=True)
        sb3_check(ChatteringEnv(**kw), warn=True)
    env = ChatteringEnv(**kw)
    env.reset(seed=3)
    twin = pickle.loads(pickle.dumps(env))
    a = env.action_space.sample()
    np.testing.assert_array_equal(env.step(a)[0], twin.step(a)[0])
