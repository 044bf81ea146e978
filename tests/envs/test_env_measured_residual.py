"""``ChatteringMeasuredResidual-v0``: setting B with residual actions around ``hb_identify``."""

import math

import gymnasium as gym
import numpy as np
import pytest

import chatter_gym  # noqa: F401 - registers the ids
from baselines.identify import HbIdentifyPolicy
from chatter_gym.envs import ChatteringVectorEnv, unsquash_log
from chatter_gym.envs.registration import MEASURED_RESIDUAL_ENV_ID, env_kwargs_of
from chatter_gym.hb import hb_reward_rule_picks_sta
from chatter_gym.hb.identify import estimate_mu
from chatter_gym.params import FirstOrderSMC, SuperTwisting

STEPS = 12
# an STA cell, the rule's switch region under drift (mu Omega ~ 0.1-0.2), a FOSMC cell
CONDITIONS = [(3e-3, 4.0), (0.2, 0.5), (5e-4, 300.0), (0.06, 30.0)]


def _rollout(env_id, act, cond, drift, seeds=(3, 4)):
    env = ChatteringVectorEnv(len(seeds), max_episode_steps=STEPS, **env_kwargs_of(env_id, {"drift": drift}))
    obs, _ = env.reset(seed=list(seeds), options={"mu": cond[0], "alpha": 1.0, "Omega": cond[1]})
    rewards, families, observations = [], [], [obs]
    for _ in range(STEPS):
        obs, r, term, trunc, info = env.step(act(obs))
        assert not term.any()
        rewards.append(r)
        families.append(info["sta"])
        observations.append(obs)
    env.close()
    return np.array(rewards), np.array(families), np.array(observations)


@pytest.mark.parametrize("drift", [0.05, 0.0])
@pytest.mark.parametrize("cond", CONDITIONS)
def test_zero_residual_is_hb_identify_bit_for_bit(cond, drift):
    pol = HbIdentifyPolicy(env_kwargs={"drift": drift})
    r_id, f_id, _ = _rollout("ChatteringMeasured-v0", lambda o: pol.predict(o)[0], cond, drift)
    r0, f0, obs = _rollout(MEASURED_RESIDUAL_ENV_ID, lambda o: np.zeros((len(o), 4), np.float32), cond, drift)
    np.testing.assert_array_equal(f0, f_id)  # the same family every step
    np.testing.assert_array_equal(r0, r_id)  # and the same gains: the same rewards
    assert np.all(np.abs(obs) <= 1.0) and np.all(np.isfinite(obs))


def test_observation_carries_the_base_estimate_and_families():
    assert gym.spec(MEASURED_RESIDUAL_ENV_ID).kwargs["drift"] > 0
    # nominal loop (no disturbance, no drift): HB's inversion recovers mu within 1 % for either family
    env = gym.make(MEASURED_RESIDUAL_ENV_ID, drift=0.0, disturbance_scale=0.0)
    assert env.observation_space.shape == (12,) and env.action_space.shape == (4,)
    assert env.spec.max_episode_steps == 40
    obs, info = env.reset(seed=1, options={"mu": 0.01, "alpha": 1.0, "Omega": 4.0})
    for a0 in (0.0, -1.0, 0.0):
        obs, _, _, _, info = env.step(np.array([a0, 0.0, 0.0, 0.0], np.float32))
        ctrl = SuperTwisting(info["k1"], info["k2"]) if info["sta"] else FirstOrderSMC(info["M"])
        mu_hat = estimate_mu(ctrl, info["frequency"], info["amplitude"])
        # the estimate is the interval's own inversion
        assert unsquash_log(obs[9], "mu") == pytest.approx(mu_hat, rel=1e-5)
        assert mu_hat == pytest.approx(0.01, rel=0.01)
        assert obs[10] == (1.0 if info["sta"] else -1.0)
        base_sta = hb_reward_rule_picks_sta(mu_hat, info["delta"], info["Delta"], env.unwrapped.action_map.rule_c1)
        assert obs[11] == (1.0 if base_sta else -1.0)
    # a0 = -1 overrides the base's STA (mu Omega ~ 0.04: the base keeps STA) for one step
    assert obs[11] == 1.0


def test_family_override_and_deterministic_reset():
    a = np.array([[-1.0, 0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 0.0]], np.float32)
    r1, f1, o1 = _rollout(MEASURED_RESIDUAL_ENV_ID, lambda o: a, (3e-3, 4.0), 0.05)
    r2, f2, o2 = _rollout(MEASURED_RESIDUAL_ENV_ID, lambda o: a, (3e-3, 4.0), 0.05)
    np.testing.assert_array_equal(o1, o2)
    np.testing.assert_array_equal(r1, r2)
    assert not f1[:, 0].any() and f1[:, 1].all()  # -1 forces FOSMC where the base picks STA
    assert math.isfinite(r1.sum())
