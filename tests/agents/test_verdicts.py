"""Verdicts as statistics: the classes on constructed paired samples, CRN, the legacy rule, the ulp flip."""

import json
from pathlib import Path

import numpy as np
import pytest

from agents import verdicts as V
from agents.aggregate import verdict_stats
from agents.compare import row_verdicts

TOL = 0.01
ROOT = Path(__file__).resolve().parents[2]


def _paired(shift, sd, k=16, cells=1, seed=0):
    """Reference rewards with a large shared noise (sd 1, as at small mu*Omega) and the learned
    = reference + shift + its own small noise of sd ``sd``: the difference's mean and spread are known."""
    rng = np.random.default_rng(seed)
    ref = rng.normal(2.0, 1.0, size=(cells, k))
    return ref + shift + rng.normal(0.0, sd, size=(cells, k)), ref


@pytest.mark.parametrize("shift, sd, expect", [
    (+0.05, 0.005, {"at_least": True, "better": True, "worse": False}),    # clearly better
    (0.0, 0.005, {"at_least": True, "better": False, "worse": False}),     # a tie: at least as good, not better
    (-0.005, 0.002, {"at_least": True, "better": False, "worse": False}),  # below, but within the tolerance
    (-0.05, 0.005, {"at_least": False, "better": False, "worse": True}),   # clearly worse
    (-0.015, 0.05, {"at_least": False, "better": False, "worse": False}),  # not resolved by 16 episodes
])
def test_each_class_on_constructed_paired_samples(shift, sd, expect):
    learned, ref = _paired(shift, sd)
    v = V.cell_verdicts(learned, ref, tol=TOL)
    assert {c: bool(v[c][0]) for c in V.CLASSES} == expect
    assert v["mean"][0] == pytest.approx(shift, abs=4 * sd / 4)  # the mean difference, to ~4 standard errors


def test_the_interval_has_the_normal_width_and_pairing_is_what_resolves_it():
    # closed form: the percentile interval of a mean of K draws of sd s is ~ +-1.96 s / sqrt(K)
    k, sd = 400, 0.03
    learned, ref = _paired(0.0, sd, k=k)
    m, lo, hi = V.paired_bootstrap_ci(learned - ref, reps=4000)
    assert (hi - lo)[0] / 2 == pytest.approx(1.96 * sd / np.sqrt(k), rel=0.15)
    # the same +0.05 advantage: resolved with the shared noise, not with independent noise (sd 1)
    learned, ref = _paired(0.05, 0.005)
    assert V.cell_verdicts(learned, ref)["better"][0]
    unpaired = np.random.default_rng(7).normal(2.05, 1.0, size=ref.shape)
    assert not V.cell_verdicts(unpaired, ref)["better"][0]


def test_both_rules_and_the_fractions():
    t, f = np.array([True, True, False]), np.array([False, True, False])
    a = {"at_least": t, "better": f, "worse": ~t}
    b = {"at_least": f | ~t, "better": f, "worse": np.array([True, False, False])}
    ab = V.both(a, b)
    assert ab["at_least"].tolist() == [False, True, False]
    assert ab["worse"].tolist() == [True, False, True]
    fr = V.class_fractions(ab)
    assert fr == {"at_least": pytest.approx(1 / 3), "better": pytest.approx(1 / 3), "worse": pytest.approx(2 / 3),
                  "undecided": 0.0}


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="scoring must be one of"):
        V.check_scoring("one")
    with pytest.raises(ValueError, match="same shape|one shape"):
        V.cell_verdicts(np.zeros((2, 3)), np.zeros((2, 4)))
    with pytest.raises(ValueError, match="finite"):
        V.cell_verdicts([[np.nan]], [[0.0]])
    with pytest.raises(ValueError, match="n_episodes must be >= 2"):
        V.scoring_settings("paired", 1)
    assert V.episodes_needed(0.02, TOL) == 16  # (1.96 * 2)^2 = 15.4
    assert V.episodes_needed(0.0261, TOL) == 27  # the mu* rule's median cell: within PAIRED_EPISODES
    assert V.episodes_needed(0.0261, TOL) <= V.PAIRED_EPISODES < V.episodes_needed(0.0322, TOL)


def test_the_paired_scoring_never_scores_a_reference_on_the_episodes_it_was_searched_on():
    from baselines.table import TABLE_SEED

    plan = V.scoring_settings("paired")
    assert plan["n_episodes"] == plan["search_episodes"] == V.PAIRED_EPISODES
    scoring = set(range(plan["seed"], plan["seed"] + plan["n_episodes"]))
    search = set(range(plan["search_seed"], plan["search_seed"] + plan["search_episodes"]))
    assert not scoring & search and TABLE_SEED not in scoring
    for bad in (V.SEARCH_SEED - 3, V.SEARCH_SEED + 3, TABLE_SEED - 1):  # each range meets a search's
        with pytest.raises(ValueError, match="must not meet"):
            V.scoring_settings("paired", 4, seed=bad)
    assert V.scoring_settings("paired", 4, seed=TABLE_SEED - 4)["seed"] == TABLE_SEED - 4  # just below: fine
    assert V.scoring_settings("paired", 4, seed=V.SEARCH_SEED + 4)["seed"] == V.SEARCH_SEED + 4  # just above
    with pytest.raises(ValueError, match="seed must be an integer >= 0"):
        V.scoring_settings("paired", 4, seed=-1)
    with pytest.raises(ValueError, match="n_episodes must be an integer >= 1"):
        V.scoring_settings("legacy", 0)
    # legacy: the oracle searched on the very episodes it is scored on (the published reports)
    assert V.scoring_settings("legacy", 3, seed=7) == {"n_episodes": 3, "seed": 7, "search_seed": 7, "search_episodes": 3}


def test_the_ulp_probe_moves_every_coefficient_of_both_maps_and_only_inside():
    from agents.ulp_probe import PROBES, shifted_maps
    from chatter_gym.envs.residual import ResidualActionMap
    from chatter_gym.envs.spaces import ActionMap

    a = np.array([[0.3, -0.2, 0.7, 0.1], [-0.4, 0.05, -0.9, 0.6]])
    maps = [(ActionMap("hybrid"), {}), (ResidualActionMap(rule_c1=1.737), {"rule_sta": np.array([True, False])})]
    before = [m.coefficients(a, **kw) for m, kw in maps]
    for ulps in (*PROBES.values(), 3):
        with shifted_maps(ulps):
            inside = [m.coefficients(a, **kw) for m, kw in maps]
        for b, i in zip(before, inside):
            for k in ("c1", "c2", "m"):
                want = b[k]
                for _ in range(abs(ulps)):
                    want = np.nextafter(want, np.inf if ulps > 0 else -np.inf)
                assert np.array_equal(i[k], want) and not np.array_equal(i[k], b[k])
            assert np.array_equal(i["sta"], b["sta"])  # the family is not a coefficient
    after = [m.coefficients(a, **kw) for m, kw in maps]
    assert all(np.array_equal(b[k], x[k]) for b, x in zip(before, after) for k in b)
    for bad in (0, 1.0, True):
        with pytest.raises(ValueError, match="ulps must be a nonzero integer"):
            with shifted_maps(bad):
                pass
    with pytest.raises(ValueError, match="paired report"):
        from agents.ulp_probe import probe_report

        probe_report("models/study/A/seed_0", {"scoring": "legacy"}, 1)
    with pytest.raises(ValueError, match="other physics code"):
        probe_report("models/study/A/seed_0", {"scoring": "paired", "physics": "0123456789abcdef"}, 1)


def test_the_legacy_option_gives_the_published_fractions_of_a_stored_report():
    path = ROOT / "models/study/A/seed_0/compare/compare.json"
    rep = json.loads(path.read_text())
    assert rep["n_episodes"] == 1 and "scoring" not in rep  # written under the one-episode protocol
    v = row_verdicts(rep["conditions"])
    for ref in ("mu_star_rule", "hb_reward_rule", "oracle_table"):
        assert V.class_fractions(v[ref])["at_least"] == rep["summary"][f"fraction_at_least_{ref}"]
    assert V.scoring_settings("legacy") == {"n_episodes": 1, "seed": 0, "search_seed": 0, "search_episodes": 1}


def _report(learned, rule):
    rows = [{"mu": 0.01 * (j + 1), "alpha": 1.0, "Omega": 10.0, "set": "between",
             "policies": {"learned": {"reward": float(np.mean(le)), "episode_rewards": list(map(float, le))},
                          "mu_star_rule": {"reward": float(np.mean(ru)), "episode_rewards": list(map(float, ru))},
                          "hb_reward_rule": {"reward": float(np.mean(ru)), "episode_rewards": list(map(float, ru))}}}
            for j, (le, ru) in enumerate(zip(learned, rule))]
    return {"model": "m", "scoring": "paired", "conditions": rows}


def test_a_verdict_that_flips_under_one_ulp_is_undecided():
    # cell 0 sits exactly on the tolerance line: at least as good, and one ulp lower it is not;
    # cell 1 is far from every line. The probe report is the base one with the learned rewards one ulp down.
    rule = np.array([[0.5, 0.5], [0.5, 0.5]])
    learned = np.array([rule[0] - TOL, [0.7, 0.71]])  # on the line: learned >= rule - tol holds, with equality
    base = _report(learned, rule)
    probe = _report(np.nextafter(learned, -np.inf), rule)
    vb, vp = row_verdicts(base["conditions"]), row_verdicts(probe["conditions"])
    assert vb["mu_star_rule"]["at_least"].tolist() == [True, True]
    assert vp["mu_star_rule"]["at_least"].tolist() == [False, True]
    und = V.undecided(vb["mu_star_rule"], [vp["mu_star_rule"]])
    assert und.tolist() == [True, False]
    stats = verdict_stats([base, base], [[probe], [probe]], reps=50)
    assert stats["mu_star_rule"]["undecided"]["mean"] == 0.5
    assert stats["mu_star_rule"]["at_least"]["mean"] == 0.5  # the undecided cell is not counted as won
    assert stats["both_rules"]["undecided"]["mean"] == 0.5
    assert verdict_stats([base, base], reps=50)["mu_star_rule"]["at_least"]["mean"] == 1.0  # no probe: decided


def test_under_the_probe_the_zero_residual_is_still_the_rule_bit_for_bit():
    # the residual map's zero action applies the rule's coefficients exactly; under a probe both move
    # by the same one ulp (not the residual twice: its record of the rule is not a gain the kernel gets)
    from agents.ulp_probe import shifted_maps
    from chatter_gym.envs.residual import ResidualActionMap
    from chatter_gym.envs.spaces import ActionMap
    from chatter_gym.params import FirstOrderSMC, SuperTwisting

    exact = ResidualActionMap(rule_c1=1.737).rule_coefficients
    for ulps in (1, -1):
        with shifted_maps(ulps):
            res = ResidualActionMap(rule_c1=1.737)  # built inside, as the probe's envs are
            assert res.rule_coefficients == exact
            amap = ActionMap("hybrid", res.c1_range, res.c2_range, res.m_range)
            zero = res.coefficients(np.zeros((2, 4)), rule_sta=np.array([True, False]))
            for i, ctrl, keys in ((0, SuperTwisting(1.737, 1.1), ("c1", "c2")), (1, FirstOrderSMC(1.1), ("m",))):
                rule = amap.coefficients(np.asarray(amap.gains_to_action(ctrl, 1.0, 1.0), dtype=float))
                for k in keys:
                    assert float(zero[k][i]) == float(rule[k]) == float(np.nextafter(exact[k], ulps * np.inf))
