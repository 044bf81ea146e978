"""The training bar ends at the step count where training really stops, on a fresh run and on resume."""

import io

import pytest

pytest.importorskip("stable_baselines3")

from stable_baselines3 import PPO  # noqa: E402
from stable_baselines3.common.env_util import make_vec_env  # noqa: E402

from agents.callbacks import TqdmCallback, final_timesteps  # noqa: E402


def test_final_timesteps_rounds_up_to_whole_rollouts():
    assert final_timesteps(0, 60_000, 1024) == 60_416  # the quick preset's 16 envs x 64 steps
    assert final_timesteps(0, 1024, 1024) == 1024
    assert final_timesteps(0, 1, 1024) == 1024
    assert final_timesteps(64, 100, 32) == 128  # on resume, whole rollouts from the step reached
    assert final_timesteps(200, 100, 32) == 200  # nothing left to run


@pytest.fixture
def quiet_tqdm(monkeypatch):
    import tqdm.auto

    real = tqdm.auto.tqdm
    monkeypatch.setattr(tqdm.auto, "tqdm", lambda *a, **k: real(*a, **{**k, "file": io.StringIO()}))


def test_the_bar_total_is_the_steps_run(quiet_tqdm):
    env = make_vec_env("CartPole-v1", n_envs=2, seed=0)  # 2 envs x 16 steps: rollouts of 32
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=16, n_epochs=1, seed=0, device="cpu",
                policy_kwargs={"net_arch": [8]})
    cb = TqdmCallback(50)
    model.learn(50, callback=cb)
    assert model.num_timesteps == 64
    assert cb.bar.total == cb.bar.n == 64  # not 64/50, then "64step"
    # resumed as agents.training.train resumes (the remaining steps, the step count kept)
    cb = TqdmCallback(150)
    model.learn(150 - model.num_timesteps, callback=cb, reset_num_timesteps=False)
    assert model.num_timesteps == 160
    assert (cb.bar.total, cb.bar.n, cb.bar.n - cb.bar.initial) == (160, 160, 96)
    env.close()
