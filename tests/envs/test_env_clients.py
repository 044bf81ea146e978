"""Registered ids and the client recipes of docs/env.md: SB3 episode statistics through the project's
adapter, ``SubprocVecEnv`` workers from the id alone, RecordVideo."""

import re
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import chatter_gym  # noqa: F401
from chatter_gym.envs import ENV_ID, VARIANTS


def test_registered_ids_carry_their_arguments():
    assert set(VARIANTS) <= set(gym.registry) and ENV_ID in VARIANTS
    env = gym.make("ChatteringHybrid-v0")
    assert env.action_space.shape == (4,) and env.spec.max_episode_steps == 20
    cfg = env.unwrapped.config
    assert cfg.controller == "hybrid" and tuple(cfg.c2_range) == (1.1, 8.0) and tuple(cfg.m_range) == (1.1, 8.0)
    venv = gym.make_vec("ChatteringHybrid-v0", num_envs=2)
    assert venv.single_action_space.shape == (4,)
    # the prefixed form imports the package itself, and explicit kwargs still override the built-in ones
    assert gym.make("chatter_gym:ChatteringHybrid-v0", controller="sta").action_space.shape == (2,)
    venv.close()


def test_docs_table_of_registered_ids_matches_the_registry():
    # docs/env.md's table is what a user reads: every registered id is a row, with each built-in
    # argument named and the id's episode length (this table once lagged two ids behind).
    text = (Path(__file__).parents[2] / "docs" / "env.md").read_text()
    table = text.split("## Registered ids", 1)[1].split("\n\n**", 1)[0]
    rows = {m.group(1): m.group(0) for m in re.finditer(r"^\| `([A-Za-z]+-v\d+)` \|.*$", table, re.M)}
    assert set(rows) == set(VARIANTS)
    for env_id, kwargs in VARIANTS.items():
        cells = [c.strip() for c in rows[env_id].strip("|").split("|")]
        assert all(f"`{key}=" in cells[1] for key in kwargs), (env_id, cells[1])
        assert int(cells[2]) == gym.spec(env_id).max_episode_steps, env_id


@pytest.mark.parametrize("env_id", sorted(VARIANTS))
def test_no_registered_id_is_called_out_of_date(env_id):
    # Gymnasium calls an id out of date when the same name is registered with a higher version: a
    # variant of an env gets its own name, so the env of a published study never warns.
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        gym.make(env_id).close()
    assert not [w for w in caught if "out of date" in str(w.message)]


def test_unknown_env_argument_is_a_clear_error():
    with pytest.raises(ValueError, match=r"unknown env argument.*'foo'.*valid arguments"):
        gym.make(ENV_ID, foo=1)


def test_sb3_adapter_has_monitor_episode_statistics():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3 import PPO
    from stable_baselines3.common.evaluation import evaluate_policy

    from chatter_gym.envs.sb3 import make_sb3_vec_env

    env = make_sb3_vec_env(4, seed=0, env_id="ChatteringHybrid-v0")
    model = PPO("MlpPolicy", env, n_steps=20, batch_size=40, n_epochs=1, seed=0, policy_kwargs={"net_arch": [8]})
    model.learn(160)
    assert len(model.ep_info_buffer) == 8  # 4 envs x 2 episodes of 20 steps
    assert all(e["l"] == 20 and np.isfinite(e["r"]) for e in model.ep_info_buffer)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # no "not wrapped with a Monitor wrapper" warning
        rewards, lengths = evaluate_policy(model, env, n_eval_episodes=4, return_episode_rewards=True)
    assert lengths == [20] * 4 and np.all(np.isfinite(rewards))


@pytest.mark.slow  # required evidence: stays in the default run
def test_subproc_vec_env_workers_build_the_env_from_the_id_alone():
    pytest.importorskip("stable_baselines3")
    from stable_baselines3.common.env_util import make_vec_env
    from stable_baselines3.common.vec_env import SubprocVecEnv

    # spawn: the workers never imported chatter_gym; the "chatter_gym:" prefix does it
    venv = make_vec_env("chatter_gym:ChatteringHybrid-v0", n_envs=1, seed=0, vec_env_cls=SubprocVecEnv,
                        vec_env_kwargs={"start_method": "spawn"})
    try:
        obs = venv.reset()
        obs, reward, done, info = venv.step(np.zeros((1, 4), np.float32))
        assert obs.shape == (1, 3) and np.all(np.isfinite(reward)) and "episode" not in info[0]
    finally:
        venv.close()


def test_record_video_writes_an_mp4(tmp_path):
    pytest.importorskip("moviepy")
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make("ChatteringHybrid-v0", render_mode="rgb_array", max_episode_steps=3), str(tmp_path),
                      episode_trigger=lambda e: True)
    env.reset(seed=0)
    for _ in range(3):
        env.step(env.action_space.sample())
    env.close()
    assert [p.suffix for p in tmp_path.iterdir()] == [".mp4"]


@pytest.mark.parametrize("env_id", sorted(VARIANTS))
def test_gymnasium_checker_passes_on_every_registered_id(env_id):
    from gymnasium.utils.env_checker import check_env

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        check_env(gym.make(env_id).unwrapped, skip_render_check=True)


def test_the_rejected_detent_variant_is_a_keyword_not_an_id():
    assert "ChatteringResidualDetent-v0" not in gym.registry
    env = gym.make("ChatteringResidual-v0", residual_detent=True)
    assert env.unwrapped.config.residual_detent and env.unwrapped.config.action_map.c1_detent is not None
    env.close()
