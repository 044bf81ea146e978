"""``mu_omega`` features: one number per condition, equal wherever the reward cannot tell conditions apart."""

import numpy as np
import pytest

torch = pytest.importorskip("torch")

import gymnasium as gym  # noqa: E402

from agents.config import policy_kwargs_from_config  # noqa: E402
from agents.features import MuOmegaFeatures  # noqa: E402
from chatter_gym.envs import squash_log  # noqa: E402


def _obs(mu, alpha, Omega):
    return [squash_log(mu, "mu"), squash_log(alpha, "delta"), squash_log(alpha * Omega, "Delta")]


def test_mu_omega_feature_depends_on_mu_omega_only():
    f = MuOmegaFeatures(gym.spaces.Box(-1, 1, (3,)))
    obs = torch.tensor([_obs(0.01, 1.0, 10.0), _obs(1e-3, 2.0, 100.0), _obs(0.1, 0.5, 1.0), _obs(5e-4, 1.0, 300.0)],
                       dtype=torch.float32)
    out = f(obs).numpy().ravel()
    assert out[0] == pytest.approx(out[1], abs=1e-5) and out[0] == pytest.approx(out[2], abs=1e-5)
    assert out[3] * 2 - 1 == pytest.approx(np.log10(0.15), abs=1e-5)  # (log10 x + 1) / 2


def test_extractor_by_name_only():
    assert policy_kwargs_from_config({"features_extractor_class": "mu_omega"})["features_extractor_class"] is MuOmegaFeatures
    with pytest.raises(ValueError, match="features_extractor_class"):
        policy_kwargs_from_config({"features_extractor_class": "os.system"})
    with pytest.raises(ValueError, match="observation_space"):
        MuOmegaFeatures(gym.spaces.Box(-1, 1, (9,)))


def test_measured_scaled_features_are_scale_free():
    from agents.features import MeasuredScaledFeatures

    f = MeasuredScaledFeatures(gym.spaces.Box(-1, 1, (9,)))
    act = [0.5, 0.1, -1.0, 0.0]

    def obs(A, w, P, delta, Delta):
        return [squash_log(A, "amplitude"), squash_log(w, "frequency"), squash_log(P, "power"), *act,
                squash_log(delta, "delta"), squash_log(Delta, "Delta")]

    # the same loop scaled: delta x 2, Delta x 5 -> A x 4/5, omega x 5/2, P x 4
    a = f(torch.tensor([obs(0.01, 100.0, 0.3, 1.0, 10.0), obs(0.008, 250.0, 1.2, 2.0, 50.0)], dtype=torch.float32))
    np.testing.assert_allclose(a[0].numpy(), a[1].numpy(), atol=1e-5)
    np.testing.assert_allclose(a[0, 3:].numpy(), act, atol=1e-7)
    assert a.shape == (2, 7)


def test_mu_omega_fourier_features_are_functions_of_mu_omega():
    f = MuOmegaFeatures(gym.spaces.Box(-1, 1, (3,)), frequencies=(1.0, 4.0))
    obs = torch.tensor([_obs(0.01, 1.0, 10.0), _obs(1e-3, 2.0, 100.0), _obs(5e-4, 1.0, 300.0)], dtype=torch.float32)
    out = f(obs).numpy()
    assert out.shape == (3, 5) and f.features_dim == 5
    np.testing.assert_allclose(out[0], out[1], atol=1e-4)
    lx = np.log10(0.15)
    expected = [np.sin(2 * np.pi * lx), np.sin(8 * np.pi * lx), np.cos(2 * np.pi * lx), np.cos(8 * np.pi * lx)]
    np.testing.assert_allclose(out[2, 1:], expected, atol=1e-4)
    with pytest.raises(ValueError, match="frequencies"):
        MuOmegaFeatures(gym.spaces.Box(-1, 1, (3,)), frequencies=(0.0,))


def test_identified_features_scale_free_and_see_the_base_estimate():
    from agents.features import IdentifiedFeatures, MeasuredScaledFeatures

    f = IdentifiedFeatures(gym.spaces.Box(-1, 1, (12,)), frequencies=(1.0, 2.0))
    g = MeasuredScaledFeatures(gym.spaces.Box(-1, 1, (9,)))
    act = [0.5, 0.1, -1.0, 0.0]

    def obs(A, w, P, delta, Delta, mu_hat, applied, base):
        return [squash_log(A, "amplitude"), squash_log(w, "frequency"), squash_log(P, "power"), *act,
                squash_log(delta, "delta"), squash_log(Delta, "Delta"), squash_log(mu_hat, "mu"), applied, base]

    # the same loop scaled (delta x 2, Delta x 5: Omega x 5/2, mu_hat x 2/5): the same features
    o = torch.tensor([obs(0.01, 100.0, 0.3, 1.0, 10.0, 0.02, 1.0, -1.0),
                      obs(0.008, 250.0, 1.2, 2.0, 50.0, 0.008, 1.0, -1.0)], dtype=torch.float32)
    out = f(o)
    assert out.shape == (2, 7 + 2 + 1 + 4) and f.features_dim == 14
    np.testing.assert_allclose(out[0].numpy(), out[1].numpy(), atol=1e-4)
    np.testing.assert_allclose(out[:, :7].numpy(), g(o[:, :9]).numpy(), atol=0)  # the measured part as B's
    np.testing.assert_allclose(out[0, 7:9].numpy(), [1.0, -1.0])
    lx = np.log10(0.02 * 10.0)  # mu_hat * Delta / delta
    assert out[0, 9].item() == pytest.approx((lx + 1) / 2, abs=1e-5)
    assert out[0, 10].item() == pytest.approx(np.sin(2 * np.pi * lx), abs=1e-4)
    with pytest.raises(ValueError, match="observation_space"):
        IdentifiedFeatures(gym.spaces.Box(-1, 1, (9,)))
