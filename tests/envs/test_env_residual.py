"""``actions="residual"`` (ChatteringResidual-v0): actions as corrections of hb_reward_rule.

``run_episodes(controller="residual")`` is the baselines' name of that action space (the hybrid family with
residual actions)."""

import math

import gymnasium as gym
import numpy as np
import pytest

import chatter_gym  # noqa: F401 - registers the ids
from baselines.model_based import HbRewardRulePolicy
from baselines.rollout import episode_rewards, protocol_env, run_episodes
from chatter_gym.envs import ChatteringVectorEnv
from chatter_gym.envs.residual import RESIDUAL_DEADBAND, ResidualActionMap
from chatter_gym.params import FirstOrderSMC, SuperTwisting

KW = {"c2_range": (1.1, 8.0), "m_range": (1.1, 8.0), "max_episode_steps": 3}
# an STA cell, the rule's switch region, and a FOSMC cell (mu * Omega = 0.006, 0.24, 18)
CONDITIONS = [{"mu": 5e-4, "alpha": 1.0, "Omega": 12.0}, {"mu": 0.06, "alpha": 1.3, "Omega": 4.0},
              {"mu": 0.06, "alpha": 1.0, "Omega": 300.0}]


def _rule_reward(cond, seeds):
    p = HbRewardRulePolicy(env_kwargs=KW).for_condition(cond)
    controller, act = protocol_env(p.controller, lambda obs: p.predict(obs)[0], "hybrid")
    return episode_rewards(run_episodes(act, cond, controller=controller, env_kwargs=KW, seeds=seeds))


@pytest.mark.parametrize("cond", CONDITIONS)
def test_zero_residual_is_hb_reward_rule_exactly(cond):
    seeds = [0, 1]
    zero = episode_rewards(run_episodes(lambda obs: np.zeros((len(seeds), 4)), cond, controller="residual",
                                        env_kwargs=KW, seeds=seeds))
    # bit for bit: the same family and the same gains as the baseline, scored in the same (hybrid) env
    np.testing.assert_array_equal(zero, _rule_reward(cond, seeds))
    inside = episode_rewards(run_episodes(lambda obs: np.full((len(seeds), 4), 0.9 * RESIDUAL_DEADBAND), cond,
                                          controller="residual", env_kwargs=KW, seeds=seeds))
    np.testing.assert_array_equal(inside, zero)  # the dead band applies the rule too


def test_registered_id_and_the_rule_family_follow_the_condition():
    env = gym.make("ChatteringResidual-v0")
    assert env.unwrapped.config.controller == "hybrid" and env.unwrapped.config.actions == "residual"
    rule = HbRewardRulePolicy(env_kwargs={"c2_range": (1.1, 8.0), "m_range": (1.1, 8.0)})
    for cond in CONDITIONS:
        env.reset(seed=0, options=cond)
        _, _, _, _, info = env.step(np.zeros(4, np.float32))
        g = rule.gains(cond["mu"], cond["alpha"], cond["alpha"] * cond["Omega"])
        assert info["sta"] == isinstance(g, SuperTwisting)
        if info["sta"]:
            assert info["k1"] == pytest.approx(g.k1, rel=1e-6) and info["k2"] == pytest.approx(g.k2, rel=1e-6)
        else:
            assert info["M"] == pytest.approx(g.M, rel=1e-12)
    env.close()


def test_residual_map_bounds_reflection_and_inverse():
    amap = ResidualActionMap(1.7366, 2.0, (0.5, 8.0), (1.1, 8.0), (1.1, 8.0))
    c = amap.coefficients(np.array([[0.0, 1.0, -1.0, -1.0], [0.6, -1.0, 1.0, 0.55]]), rule_sta=[False, False])
    assert list(c["sta"]) == [False, True]  # |a_select| > 1/2 overrides the rule's family
    assert c["c1"][0] == pytest.approx(2 * amap.rule_coefficients["c1"]) and c["c1"][1] == pytest.approx(0.8683, 1e-3)
    # the rule's c2 and m sit on the box's lower edge: a negative correction is reflected into the box
    assert c["c2"][0] == pytest.approx(2.2) and c["c2"][1] == pytest.approx(2.2) and c["m"][0] == pytest.approx(2.2)
    b = RESIDUAL_DEADBAND
    assert c["m"][1] == pytest.approx(1.1 * 2 ** ((0.55 - b) / (1 - b)))
    for ctrl, rule_sta in ((SuperTwisting(2.0 * math.sqrt(3.0), 1.3 * 3.0), False), (FirstOrderSMC(1.5 * 2.0), True),
                           (SuperTwisting(1.6 * math.sqrt(3.0), 1.1 * 3.0), True)):
        back = amap.action_to_gains(amap.gains_to_action(ctrl, 2.0, 3.0, rule_sta), 2.0, 3.0, rule_sta)
        assert type(back) is type(ctrl)
        for k in ("k1", "k2", "M"):
            if hasattr(ctrl, k):
                assert getattr(back, k) == pytest.approx(getattr(ctrl, k), rel=1e-5)


def test_residual_rejects_bad_arguments():
    with pytest.raises(ValueError, match="residual_scale"):
        gym.make("ChatteringResidual-v0", residual_scale=0.5)
    with pytest.raises(ValueError, match="m_range"):  # the rule's M = 1.1 delta must be applicable
        gym.make("Chattering-v0", controller="hybrid", actions="residual", m_range=(1.5, 8.0))
    with pytest.raises(ValueError, match="controller"):
        gym.make("Chattering-v0", controller="resid")
    with pytest.raises(ValueError, match="actions"):
        gym.make("Chattering-v0", controller="hybrid", actions="relative")
    with pytest.raises(ValueError, match="rule_sta"):
        ResidualActionMap(1.7).coefficients(np.zeros(4))


def test_residual_vector_env_is_deterministic_and_matches_single_envs():
    kw = {"controller": "hybrid", "actions": "residual", "c2_range": (1.1, 8.0), "m_range": (1.1, 8.0)}
    acts = np.random.default_rng(3).uniform(-1, 1, (3, 2, 4)).astype(np.float32)
    out = []
    for _ in range(2):
        venv = ChatteringVectorEnv(2, **kw)
        venv.reset(seed=7)
        out.append([venv.step(a)[1] for a in acts])
        venv.close()
    np.testing.assert_array_equal(out[0], out[1])
    env = gym.make("Chattering-v0", **kw)
    env.reset(seed=8)
    single = [env.step(a[1])[1] for a in acts]
    np.testing.assert_array_equal(np.array(out[0])[:, 1], single)


# residual_detent=True: the mu* rule's STA c1 as a second exact detent of a_c1
DETENT = {**KW, "residual_detent": True}
# mu* rule: STA at x = 0.006 and 0.06, FOSMC at x = 0.15 where hb_reward_rule still picks STA
MU_STAR_CONDITIONS = [{"mu": 5e-4, "alpha": 1.0, "Omega": 12.0}, {"mu": 0.015, "alpha": 1.0, "Omega": 4.0},
                      {"mu": 5e-4, "alpha": 1.0, "Omega": 300.0}]


def _lifted_reward(policy, cond, seeds):
    p = policy.for_condition(cond)
    controller, act = protocol_env(p.controller, lambda obs: p.predict(obs)[0], "hybrid")
    return episode_rewards(run_episodes(act, cond, controller=controller, env_kwargs=KW, seeds=seeds)), p.controller


@pytest.mark.parametrize("cond", MU_STAR_CONDITIONS)
def test_detent_is_the_mu_star_rule_exactly_and_zero_is_still_hb_reward_rule(cond):
    from baselines.policies import MuStarRulePolicy
    from chatter_gym.envs.residual import DETENT_BAND

    seeds = [0, 1]
    rule_sta = bool(HbRewardRulePolicy(env_kwargs=KW).gains(cond["mu"], 1.0, cond["Omega"]).__class__ is SuperTwisting)
    want, family = _lifted_reward(MuStarRulePolicy(env_kwargs=KW), cond, seeds)
    for a_c1 in (DETENT_BAND[0], 0.5, DETENT_BAND[1]):
        # keep (or override into) STA where the mu* rule picks it, FOSMC with m in the dead band otherwise
        a0 = (0.0 if rule_sta else 1.0) if family == "sta" else (-1.0 if rule_sta else 0.0)
        a = np.array([[a0, a_c1, 0.1, -0.1]] * len(seeds), np.float32)
        got = episode_rewards(run_episodes(lambda obs: a, cond, controller="residual", env_kwargs=DETENT, seeds=seeds))
        np.testing.assert_array_equal(got, want)
    zero = episode_rewards(run_episodes(lambda obs: np.zeros((len(seeds), 4)), cond, controller="residual",
                                        env_kwargs=DETENT, seeds=seeds))
    np.testing.assert_array_equal(zero, _rule_reward(cond, seeds))


def test_detent_map_is_continuous_monotone_with_the_plain_reach_and_inverse():
    from chatter_gym.designs import HB_AMPLITUDE_C1
    from chatter_gym.envs.residual import DETENT_BAND

    v0 = ResidualActionMap(1.7366, 2.0, (0.5, 8.0), (1.1, 8.0), (1.1, 8.0))
    v1 = ResidualActionMap(1.7366, 2.0, (0.5, 8.0), (1.1, 8.0), (1.1, 8.0), c1_detent=HB_AMPLITUDE_C1)
    a = np.zeros((2001, 4))
    a[:, 1] = np.linspace(-1, 1, 2001)
    c0 = v0.coefficients(a, rule_sta=True)["c1"]
    c1 = v1.coefficients(a, rule_sta=True)["c1"]
    assert np.all(np.diff(c1) >= 0) and np.max(np.abs(np.diff(np.log(c1)))) < 2e-3  # monotone, no jump
    assert c1[0] == c0[0] and c1[-1] == pytest.approx(c0[-1], rel=1e-12)  # the same reach
    np.testing.assert_array_equal(c1[a[:, 1] <= 0.25], c0[a[:, 1] <= 0.25])  # negative half and dead band unchanged
    band = (a[:, 1] >= DETENT_BAND[0]) & (a[:, 1] <= DETENT_BAND[1])
    assert band.sum() > 200 and np.all(c1[band] == v1._detent) and v1._detent == pytest.approx(HB_AMPLITUDE_C1, 1e-8)
    for c in (1.5, 1.9, HB_AMPLITUDE_C1, 2.3, 3.4):
        g = SuperTwisting(c * math.sqrt(3.0), 1.1 * 3.0)
        back = v1.action_to_gains(v1.gains_to_action(g, 2.0, 3.0, True), 2.0, 3.0, True)
        assert back.k1 == pytest.approx(g.k1, rel=1e-6)
    with pytest.raises(ValueError, match="c1_detent"):
        ResidualActionMap(1.7366, 1.1, c1_detent=HB_AMPLITUDE_C1)  # beyond the residual's reach
    with pytest.raises(ValueError, match="residual_detent"):
        gym.make("ChatteringResidual-v0", residual_detent="yes")
    env = gym.make("ChatteringResidual-v0", residual_detent=True)  # a keyword, not a registered id
    assert env.unwrapped.config.action_map.c1_detent == HB_AMPLITUDE_C1
    assert "ChatteringResidualDetent-v0" not in gym.registry
    env.close()


@pytest.mark.parametrize("offset", [0.1, 0.5, 0.9])
def test_select_offset_keeps_the_rule_at_zero_and_sets_the_override_threshold(offset):
    amap = ResidualActionMap(1.737, select_offset=offset)
    rule_sta = np.array([True, True, False, False])
    a = np.zeros((4, 4))
    a[:, 0] = [0.0, -(offset + 0.05), 0.0, offset + 0.05]
    np.testing.assert_array_equal(amap.coefficients(a, rule_sta)["sta"], [True, False, False, True])
    a[:, 0] = [-(offset - 0.05), -1.0, offset - 0.05, 1.0]  # inside the threshold: the rule; +-1: overridden
    np.testing.assert_array_equal(amap.coefficients(a, rule_sta)["sta"], [True, False, False, True])


@pytest.mark.parametrize("bad", [0.0, 1.0, -0.5, float("nan")])
def test_select_offset_out_of_range_is_refused_naming_it(bad):
    with pytest.raises(ValueError, match="residual_select_offset"):
        gym.make("ChatteringResidual-v0", residual_select_offset=bad)


def test_residual_edge_clip_keeps_the_rule_on_its_edge_and_changes_nothing_inside():
    from chatter_gym.envs.config import EnvConfig

    kw = {"controller": "hybrid", "actions": "residual", "c2_range": (1.1, 8.0), "m_range": (1.1, 8.0)}
    refl, clip = EnvConfig(**kw).action_map, EnvConfig(**kw, residual_edge="clip").action_map
    assert refl.edge == "reflect" and clip.edge == "clip"
    a = np.linspace(-1, 1, 81)
    acts = np.zeros((a.size, 4))
    acts[:, 1] = acts[:, 2] = acts[:, 3] = a
    cr, cc = refl.coefficients(acts, rule_sta=True), clip.coefficients(acts, rule_sta=True)
    rule = refl.rule_coefficients
    # c1's reach [1.737 / 2, 1.737 * 2] lies inside its box: no edge, the two maps agree everywhere
    np.testing.assert_array_equal(cc["c1"], cr["c1"])
    for k in ("c2", "m"):  # the rule sits on the robust box's lower edge (1.1)
        up = a > RESIDUAL_DEADBAND
        np.testing.assert_array_equal(cc[k][up], cr[k][up])  # into the box: the same corrections
        assert np.all(cc[k][a <= RESIDUAL_DEADBAND] == rule[k])  # toward the edge: the rule, bit for bit
        assert np.all(cr[k][a < -RESIDUAL_DEADBAND] > rule[k])  # reflection: raised on that side too


def test_residual_edge_must_be_named():
    with pytest.raises(ValueError, match="residual_edge"):
        gym.make("ChatteringResidual-v0", residual_edge="wrap")
    with pytest.raises(ValueError, match="residual_edge"):
        gym.make("Chattering-v0", residual_edge=None)
