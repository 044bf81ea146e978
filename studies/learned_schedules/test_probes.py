"""The study's probes: the residual action at the validation conditions, the reward's noise, hb_identify's bias."""

import math

import pytest

pytest.importorskip("stable_baselines3")

import chatter_gym  # noqa: E402, F401 - registers the ids


def test_action_probe_reads_a_trained_residual_model(tmp_path):
    from agents.training import train
    from studies.learned_schedules.action_probe import probe

    path = train(env_id="ChatteringResidual-v0", preset="study_asymmetric", timesteps=128, n_envs=2, seed=1,
                 out_dir=tmp_path, hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "eval_freq": 0,
                                                "checkpoint_freq": 10_000})
    r = probe(path.parent if path.is_file() else path, component=3, x_range=(1.0, 40.0))
    assert len(r["x"]) == len(r["action"]) >= 3 and all(1.0 <= x <= 40.0 for x in r["x"])
    assert all(-1.0 <= a <= 1.0 for a in r["action"]) and len(r["std"]) == 4


def test_reward_noise_at_small_x_is_the_disturbance_phase():
    from studies.learned_schedules.reward_noise import reward_noise

    (row,) = reward_noise(((6.1e-4 / 0.7, 0.7),), episodes=4, steps=3)
    assert row["x"] == pytest.approx(6.1e-4)
    # the phase drawn per episode spreads the reward far more than the c1 change moves it; pinned, it does not
    assert row["std_free"] > 10 * abs(row["difference"]) and row["std_pinned"] < 0.1 * row["std_free"]


def test_identify_bias_rows_near_the_switch():
    from studies.learned_schedules.identify_bias import identify_bias

    rows = identify_bias(drift=0.05, episodes=1, x_range=(0.11, 0.13))
    assert len(rows) == 1 and rows[0]["x"] == pytest.approx(0.122, abs=1e-3)
    r = rows[0]
    assert all(math.isfinite(r[k]) for k in ("zero", "sta", "sta+c1"))
    # under the disturbance the frequency-based estimate is high (the loop chatters slower than HB's)
    assert 1.0 < r["mu_hat_over_mu"] < 2.0
