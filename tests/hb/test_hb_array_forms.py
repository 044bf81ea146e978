"""The closed forms' array forms give the scalar functions' numbers bit for bit, element by element
(the env evaluates its references, the reward rule and the identification for all sub-envs at once;
the baselines call the scalar forms one condition at a time, and both must make the same choices)."""

import math

import numpy as np
import pytest

from chatter_gym import FirstOrderSMC, SuperTwisting
from chatter_gym.hb import (design_sta, design_sta_predictions, hb_predicted_reward, hb_predicted_rewards,
                            hb_reward_rule_picks_sta, sta_hb_reward_c1)
from chatter_gym.hb.identify import estimate_mu, estimate_mu_rows


def _conditions(n, seed):
    rng = np.random.default_rng(seed)
    return (np.exp(rng.uniform(np.log(1e-4), np.log(1.0), n)), np.exp(rng.uniform(np.log(1e-2), np.log(1e3), n)),
            np.exp(rng.uniform(np.log(1e-2), np.log(1e2), n)), rng)


@pytest.mark.parametrize("objective", ["amplitude", "power"])
def test_design_sta_predictions_are_design_sta_bit_for_bit(objective):
    mu, Delta, _, _ = _conditions(3000, 1)
    p = design_sta_predictions(Delta, mu, objective)
    for j in range(len(mu)):
        d = design_sta(float(Delta[j]), mu=float(mu[j]), objective=objective)
        assert (p.amplitude[j], p.frequency[j], p.power[j]) == (d.amplitude, d.frequency, d.power)


def test_design_sta_predictions_refuse_what_design_sta_refuses():
    with pytest.raises(ValueError, match="mu must be finite and > 0"):
        design_sta_predictions([1.0, 2.0], [0.01, -0.01])
    with pytest.raises(ValueError, match="Delta must be finite and > 0"):
        design_sta_predictions([1.0, np.nan], 0.01)
    with pytest.raises(ValueError, match=r"k2 = k2_factor \* Delta = 1.1e\+50 is out of scale"):
        design_sta_predictions([1.0, 1e50], 0.01)
    with pytest.raises(ValueError, match="objective must be one of"):
        design_sta_predictions(1.0, 0.01, "peak")


@pytest.mark.parametrize("weights", [(1.0, 1.0), (1.0, 0.25), (0.0, 1.0)])
def test_rewards_and_the_rule_are_the_scalar_ones_bit_for_bit(weights):
    mu, Delta, delta, rng = _conditions(2000, 2)
    sta = rng.random(len(mu)) < 0.5
    k1, k2, M = rng.uniform(0.5, 4.0, len(mu)) * np.sqrt(Delta), 1.1 * Delta, 1.1 * delta
    r = hb_predicted_rewards(sta, k1, k2, M, mu, Delta, *weights)
    c1 = sta_hb_reward_c1(*weights)
    picks = hb_reward_rule_picks_sta(mu, delta, Delta, c1, *weights)
    assert picks.dtype == bool and 0 < picks.mean() < 1  # both families chosen somewhere
    for j in range(len(mu)):
        ctrl = SuperTwisting(float(k1[j]), float(k2[j])) if sta[j] else FirstOrderSMC(float(M[j]))
        assert r[j] == hb_predicted_reward(ctrl, float(mu[j]), float(Delta[j]), *weights)
        one = hb_reward_rule_picks_sta(float(mu[j]), float(delta[j]), float(Delta[j]), c1, *weights)
        assert type(one) is bool and picks[j] == one


def test_estimate_mu_rows_is_estimate_mu_bit_for_bit():
    mu, Delta, delta, rng = _conditions(2000, 3)
    sta = rng.random(len(mu)) < 0.5
    k1, k2, M = rng.uniform(0.5, 4.0, len(mu)) * np.sqrt(Delta), 1.1 * Delta, 1.1 * delta
    f = np.exp(rng.uniform(0.0, 8.0, len(mu)))
    A = np.exp(rng.uniform(-12.0, 0.0, len(mu)))
    f[rng.random(len(mu)) < 0.2] = np.nan  # no oscillation measured: the amplitude is inverted
    A[rng.random(len(mu)) < 0.1] = np.inf  # nor an amplitude: None (NaN)
    f[:3], A[:3] = (0.0, -1.0, np.inf), (np.nan, 0.0, -np.inf)
    got = estimate_mu_rows(sta, k1, k2, M, f, A)
    assert np.isnan(got).any() and np.isfinite(got).any()
    for j in range(len(mu)):
        ctrl = SuperTwisting(float(k1[j]), float(k2[j])) if sta[j] else FirstOrderSMC(float(M[j]))
        one = estimate_mu(ctrl, float(f[j]), float(A[j]))
        assert (one is None and math.isnan(got[j])) or got[j] == one, j


def test_hb_predicted_rewards_refuses_bad_gains():
    with pytest.raises(ValueError, match=r"k1, k2 \(where sta\) and M \(elsewhere\) must be finite and > 0"):
        hb_predicted_rewards([True, False], [1.0, 1.0], [0.0, 1.0], [1.0, 1.0], 0.01, 1.0)
    with pytest.raises(ValueError, match=r"k1, k2 \(where sta\) and M \(elsewhere\) must be finite and > 0"):
        hb_predicted_rewards([True, False], 1.0, 1.0, [1.0, -2.0], 0.01, 1.0)
    # the other family's gains are not read
    assert np.isfinite(hb_predicted_rewards([True, False], [1.0, 0.0], [1.0, 0.0], [0.0, 1.0], 0.01, 1.0)).all()
