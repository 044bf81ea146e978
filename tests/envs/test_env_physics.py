"""Chattering-v0 physics plumbing: the reward against HB, non-robust gains, kernel rows."""

import math

import numpy as np
import pytest

from chatter_gym.envs import ChatteringEnv
from chatter_gym.envs.config import EnvConfig
from chatter_gym.envs.core import ChatteringCore
from chatter_gym.hb import design_sta
from chatter_gym.params import FirstOrderSMC, SuperTwisting
from chatter_gym.sim import controller_row


def _settled_step(env, ctrl, n=3, options=None):
    env.reset(seed=0, options=options)
    a = env.gains_to_action(ctrl)
    for _ in range(n):
        out = env.step(a)
    return out


@pytest.mark.parametrize("objective, weights", [("amplitude", (1.0, 0.0)), ("power", (0.0, 1.0))])
def test_hb_optimal_gains_score_close_to_zero_in_the_nominal_case(objective, weights):
    # nominal case of HB: F far inside the designer's bounds (here 1% of them)
    env = ChatteringEnv(w_amplitude=weights[0], w_power=weights[1], disturbance_scale=0.01)
    d = design_sta(10.0, mu=0.01, objective=objective)
    opts = {"mu": 0.01, "alpha": 1.0, "Omega": 10.0}
    _, r, term, _, info = _settled_step(env, d.controller, options=opts)
    assert not term and abs(r) < 0.05, info  # sim within ~5% of the HB prediction
    # the references are the HB values of the optimal designs, and the reward is their log ratio
    assert info["A_ref"] == design_sta(10.0, mu=0.01, objective="amplitude").amplitude
    assert info["P_ref"] == design_sta(10.0, mu=0.01, objective="power").power
    ref = {"amplitude": info["A_ref"], "power": info["P_ref"]}[objective]
    assert r == pytest.approx(-math.log(info[objective] / ref), rel=1e-12)
    # and it ranks: the same k2 with k1 off its optimum by 40% scores lower
    off = SuperTwisting(1.4 * d.controller.k1, d.controller.k2)
    assert _settled_step(env, off, options=opts)[1] < r - 0.02


def test_reward_at_a_design_is_the_sum_of_its_two_terms_and_not_above_both_hb_designs():
    env = ChatteringEnv(disturbance_scale=0.01)
    opts = {"mu": 0.003, "alpha": 1.0, "Omega": 30.0}
    rA = _settled_step(env, design_sta(30.0, mu=0.003, objective="amplitude").controller, options=opts)
    rP = _settled_step(env, design_sta(30.0, mu=0.003, objective="power").controller, options=opts)
    for _, r, _, _, info in (rA, rP):
        assert r == pytest.approx(info["reward_amplitude"] + info["reward_power"], abs=1e-12)
    assert rA[4]["reward_amplitude"] > rP[4]["reward_amplitude"]
    assert rP[4]["reward_power"] > rA[4]["reward_power"]


def test_k2_well_below_Delta_is_clearly_punished_under_a_large_disturbance():
    # large = slow and strong against the chattering: alpha / Omega >> A_ref ~ 5.6 alpha Omega mu^2.
    # (A fast F, Omega mu ~ 1, is filtered by the loop: there a small k2 is rightly not punished.)
    env = ChatteringEnv()
    opts = {"mu": 0.001, "alpha": 2.0, "Omega": 2.0, "phase": 0.0}  # dF/dt near its bound Delta
    Delta = 4.0
    good = _settled_step(env, SuperTwisting(2.127 * math.sqrt(Delta), 1.1 * Delta), n=2, options=opts)
    bad = _settled_step(env, SuperTwisting(2.127 * math.sqrt(Delta), 0.3 * Delta), n=2, options=opts)
    assert good[4]["robust"] and not bad[4]["robust"]
    assert bad[1] < good[1] - 1.0, (good[1], bad[1])


def test_fosmc_family_applies_the_relay_gain_and_measures_its_frequency():
    env = ChatteringEnv(controller="fosmc", disturbance_scale=0.0)
    _, _, _, _, info = _settled_step(env, FirstOrderSMC(1.1), options={"mu": 0.01, "alpha": 1.0, "Omega": 5.0})
    assert info["M"] == pytest.approx(1.1) and not info["sta"]
    # relay on 1/(s (mu s+1)^2): HB frequency 1/mu (000 eq. 13); the exact orbit is close to it
    assert info["frequency"] == pytest.approx(100.0, rel=0.1)


def test_actions_reach_the_kernel_as_the_simulator_rows_of_their_gains():
    cfg = EnvConfig(controller="hybrid")
    core = ChatteringCore(cfg, 2)
    core.rngs = [np.random.default_rng(1), np.random.default_rng(2)]
    core.begin_reset([0, 1])
    core.apply_actions([0, 1], np.array([[0.5, 0.1, -0.2, 0.3], [-0.5, 0.1, -0.2, 0.3]]))
    assert list(core.sta) == [True, False]
    for i in range(2):
        ctrl = cfg.action_map.action_to_gains(core.prev_action[i], core.alpha[i], core.alpha[i] * core.Omega[i])
        assert np.allclose(core.batch.ctrl[i], controller_row(ctrl), rtol=1e-12)
    assert core.batch.X[1, -1] == 0.0  # the relay runs without the integrator
