"""Asymmetric actor-critic (agents/asymmetric.py): the critic sees the critic_phase entries, the actor never."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")

import gymnasium as gym  # noqa: E402
from stable_baselines3 import PPO  # noqa: E402

import chatter_gym  # noqa: E402, F401 - registers the ids
from agents.asymmetric import AsymmetricActorCriticPolicy, policy_from_config  # noqa: E402
from agents.config import validate_config  # noqa: E402
from agents.features import MuOmegaFeatures, PrivilegedFeatures  # noqa: E402
from agents.training import load_model, train  # noqa: E402
from baselines.saved import infer_family  # noqa: E402

KW = {"features_extractor_class": PrivilegedFeatures,
      "features_extractor_kwargs": {"inner": "mu_omega", "privileged": 2, "frequencies": [1, 4]}}


def _obs(n=6, seed=0):
    return np.random.default_rng(seed).uniform(-0.9, 0.9, (n, 5)).astype(np.float32)


def test_privileged_features_are_the_inner_ones_then_the_masked_entries():
    f = PrivilegedFeatures(gym.spaces.Box(-1, 1, (5,)), inner="mu_omega", frequencies=[1, 4])
    inner = MuOmegaFeatures(gym.spaces.Box(-1, 1, (3,)), frequencies=[1, 4])
    o = torch.as_tensor(_obs())
    out = f(o)
    assert out.shape == (6, inner.features_dim + 2)
    torch.testing.assert_close(out[:, :-2], inner(o[:, :3]), rtol=0, atol=0)
    assert torch.all(out[:, -2:] == 0)  # blind by default
    f.sees_privileged.fill_(1.0)
    torch.testing.assert_close(f(o)[:, -2:], o[:, 3:], rtol=0, atol=0)


@pytest.mark.parametrize("kwargs, match", [({"privileged": 0}, "privileged"), ({"privileged": 5}, "privileged"),
                                           ({"privileged": 1.5}, "privileged"), ({"privileged": True}, "privileged"),
                                           ({"inner": "privileged"}, "inner"),
                                           ({"inner": "os.system"}, "inner")])
def test_privileged_features_reject_bad_arguments(kwargs, match):
    with pytest.raises(ValueError, match=match):
        PrivilegedFeatures(gym.spaces.Box(-1, 1, (5,)), **kwargs)


def test_actor_ignores_the_privileged_entries_and_the_critic_does_not(tmp_path):
    env = gym.make("ChatteringResidual-v0", critic_phase=True)
    model = PPO(AsymmetricActorCriticPolicy, env, policy_kwargs=KW, n_steps=32, batch_size=32, n_epochs=1,
                seed=0, device="cpu")
    model.learn(64)  # trained weights, not the initial ones
    p = model.policy
    assert p.pi_features_extractor is not p.vf_features_extractor
    assert p.pi_features_extractor.sees_privileged.item() == 0 and p.vf_features_extractor.sees_privileged.item() == 1
    obs = _obs()
    flipped = obs.copy()
    flipped[:, 3:] = -flipped[:, 3:]
    np.testing.assert_array_equal(model.predict(obs, deterministic=True)[0], model.predict(flipped, deterministic=True)[0])
    with torch.no_grad():
        v, w = p.predict_values(torch.as_tensor(obs)), p.predict_values(torch.as_tensor(flipped))
    assert not torch.allclose(v, w)
    model.save(tmp_path / "m.zip")
    back = PPO.load(tmp_path / "m.zip", device="cpu")
    assert type(back.policy) is AsymmetricActorCriticPolicy
    assert infer_family(back.action_space, back.observation_space) == ("hybrid", "full")  # 5 entries: full + phase
    np.testing.assert_array_equal(back.predict(obs, deterministic=True)[0], model.predict(obs, deterministic=True)[0])
    with torch.no_grad():
        torch.testing.assert_close(back.policy.predict_values(torch.as_tensor(obs)), v, rtol=0, atol=0)


def test_asymmetric_policy_refuses_a_shared_or_plain_extractor():
    env = gym.make("ChatteringResidual-v0", critic_phase=True)
    with pytest.raises(ValueError, match="share_features_extractor"):
        PPO(AsymmetricActorCriticPolicy, env, policy_kwargs={**KW, "share_features_extractor": True}, device="cpu")
    with pytest.raises(ValueError, match="privileged"):
        PPO(AsymmetricActorCriticPolicy, env, policy_kwargs={"features_extractor_class": MuOmegaFeatures}, device="cpu")


def test_policy_by_name_only():
    assert policy_from_config("AsymmetricMlpPolicy") is AsymmetricActorCriticPolicy
    assert policy_from_config("MlpPolicy") == "MlpPolicy"
    for bad in ("os.system", None):
        with pytest.raises(ValueError, match="policy"):
            policy_from_config(bad)
    with pytest.raises(ValueError, match="policy must be one of"):
        validate_config({"policy": "CnnPolicy"})


def test_study_asymmetric_preset_trains_saves_and_loads(tmp_path):
    path = train(env_id="ChatteringResidual-v0", preset="study_asymmetric", timesteps=128, n_envs=2, seed=1,
                 out_dir=tmp_path, hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "eval_freq": 0,
                                                "checkpoint_freq": 10_000})
    model, cfg = load_model(path)
    assert type(model.policy) is AsymmetricActorCriticPolicy and cfg["policy"] == "AsymmetricMlpPolicy"
    assert model.observation_space.shape == (5,) and cfg["env_kwargs"]["critic_phase"] is True
