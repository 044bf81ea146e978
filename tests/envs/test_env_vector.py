"""Native vector env: parity with single envs, autoreset, finiteness, SB3 adapter with PPO."""

import numpy as np
import pytest

from chatter_gym.envs import ChatteringEnv, ChatteringVectorEnv

N = 3


def _single_runs(kwargs, seed, actions, T=20):
    """N single envs with seeds seed+i, reset by hand at episode ends (as an autoreset would)."""
    out = []
    for i in range(N):
        env = ChatteringEnv(**kwargs)
        obs, _ = env.reset(seed=seed + i)
        rows, t = [(obs, 0.0, False, False)], 0
        for a in actions[:, i]:
            obs, r, term, _, info = env.step(a)
            t += 1
            trunc = t >= T and not term
            rows.append((obs, r, term, trunc))
            if term or trunc:
                obs, _ = env.reset()
                rows.append((obs, None, False, False))
                t = 0
        out.append(rows)
    return out


@pytest.mark.parametrize("kwargs", [{"controller": "hybrid", "observation": "measured"},
                                    {"controller": "sta", "drift": 0.1}])
def test_same_step_vector_env_equals_single_envs_step_for_step(kwargs):
    rng = np.random.default_rng(0)
    steps, T = 24, 10  # crosses one truncation
    venv = ChatteringVectorEnv(N, max_episode_steps=T, autoreset_mode="same_step", **kwargs)
    actions = rng.uniform(-1, 1, (steps, N, venv.single_action_space.shape[0])).astype(np.float32)
    ref = _single_runs(kwargs, 7, actions, T)
    obs, _ = venv.reset(seed=7)
    assert all(np.array_equal(obs[i], ref[i][0][0]) for i in range(N))
    pos = [1] * N
    for a in actions:
        obs, r, term, trunc, info = venv.step(a)
        for i in range(N):
            o, ri, te, tr = ref[i][pos[i]]
            assert ri == r[i] and te == term[i] and tr == trunc[i]
            if te or tr:
                assert np.array_equal(info["final_obs"][i], o)
                pos[i] += 1
                o = ref[i][pos[i]][0]
            assert np.array_equal(obs[i], o)
            pos[i] += 1


def test_next_step_autoreset_resets_with_zero_reward_on_the_step_after_the_end():
    venv = ChatteringVectorEnv(2, max_episode_steps=3)
    venv.reset(seed=1)
    for _ in range(3):
        _, _, _, trunc, _ = venv.step(np.zeros((2, 2)))
    assert trunc.all()
    obs, r, term, trunc, info = venv.step(np.zeros((2, 2)))
    assert np.all(r == 0) and not term.any() and not trunc.any()
    single = ChatteringEnv()
    single.reset(seed=1)
    for _ in range(3):
        single.step(np.zeros(2))
    assert np.array_equal(single.reset()[0], obs[0])


def test_rewards_and_observations_finite_for_10000_random_steps():
    venv = ChatteringVectorEnv(64, controller="hybrid", observation="measured")
    venv.action_space.seed(0)
    obs, _ = venv.reset(seed=0)
    seen = 0
    for _ in range(157):  # 64 x 157 > 10,000 env steps over the default ranges
        obs, r, term, trunc, info = venv.step(venv.action_space.sample())
        assert np.all(np.isfinite(r)) and np.all(np.isfinite(obs))
        assert venv.single_observation_space.contains(obs[0]) and np.all(np.abs(obs) <= 1)
        assert np.all(np.abs(r) <= 100)
        seen += 64
    assert seen >= 10_000


def test_sb3_adapter_reports_terminal_observation_and_trains_ppo():
    from stable_baselines3 import PPO

    from chatter_gym.envs.sb3 import make_sb3_vec_env

    env = make_sb3_vec_env(4, seed=0, max_episode_steps=5)
    env.reset()
    for _ in range(5):
        obs, r, done, infos = env.step(np.zeros((4, 2)))
    assert done.all() and all(i["TimeLimit.truncated"] for i in infos)
    assert all(i["terminal_observation"].shape == obs.shape[1:] for i in infos)
    assert not np.array_equal(infos[0]["terminal_observation"], obs[0])  # obs is the new episode's
    model = PPO("MlpPolicy", env, n_steps=32, batch_size=32, n_epochs=1, seed=0,
                policy_kwargs={"net_arch": [8]}, verbose=0)
    model.learn(256)
    assert model.num_timesteps >= 256
