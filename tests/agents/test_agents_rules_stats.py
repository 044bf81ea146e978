"""The comparison's keys against the reference rules (tolerance 0.01) and their CI over seeds, on
synthetic compare data."""


import numpy as np
import pytest

pytest.importorskip("rliable")

from agents.compare import POLICY_ORDER, summarize  # noqa: E402
from agents.rules import MODEL_BASED, TOLERANCE, rule_summary  # noqa: E402


def _row(mu=0.01, **rewards):
    return {"mu": mu, "alpha": 1.0, "Omega": 10.0, "set": "between",
            "policies": {n: {"reward": rewards.get(n, -5.0)} for n in POLICY_ORDER}}


def test_tolerance_is_fixed_and_applied_both_ways():
    assert TOLERANCE == 0.01
    # learned = rule - 0.005 counts as at least as good; rule - 0.02 does not
    rows = [_row(learned=0.995, mu_star_rule=1.0, hb_reward_rule=0.5, oracle=2.0),
            _row(learned=0.98, mu_star_rule=1.0, hb_reward_rule=1.0, oracle=1.005)]
    s = summarize(rows)
    assert s["tolerance"] == 0.01
    assert s["fraction_at_least_mu_star_rule"] == pytest.approx(0.5)
    assert s["fraction_at_least_hb_reward_rule"] == pytest.approx(0.5)
    # oracle share pooled over the conditions where the oracle beats the rule by more than tol:
    # only the first (the second's oracle is 0.005 above the rule)
    assert s["n_oracle_above_mu_star_rule"] == 1
    assert s["oracle_share_over_mu_star_rule"] == pytest.approx(-0.005 / 1.0)
    assert s["oracle_share_over_hb_reward_rule"] == pytest.approx(0.495 / 1.5)
    assert s["fraction_at_least_model_based"] == pytest.approx(0.5)  # every other design scores -5


def test_model_based_best_is_per_condition():
    r = {n: np.array([0.0, 0.0]) for n in MODEL_BASED}
    r["fosmc"] = np.array([3.0, 0.0])
    r["sta_hb_reward"] = np.array([0.0, 2.0])
    s = rule_summary({**r, "learned": np.array([2.995, 1.5])})
    assert s["fraction_at_least_model_based"] == pytest.approx(0.5)
    assert s["mean_reward_model_based_best"] == pytest.approx(2.5)
    assert s["oracle_share_over_hb_reward_rule"] is None  # no oracle given
    assert rule_summary({"mu_star_rule": np.zeros(2)})["fraction_at_least_mu_star_rule"] is None


def test_rule_metrics_over_synthetic_seeds_with_ci(tmp_path, compare_report):
    from agents.aggregate import aggregate_files

    rule, oracle = np.array([1.0, 1.0, 0.0, 2.0]), np.array([2.0, 1.0, 1.0, 2.0])
    seeds = [np.array([1.5, 1.0, 0.5, 2.0]), np.array([1.0, 0.5, 1.0, 2.0]), np.array([2.0, 1.0, 0.0, 1.0])]
    paths = [compare_report(tmp_path / f"s{i}" / "compare.json", s, rule, oracle) for i, s in enumerate(seeds)]
    s = aggregate_files(paths, reps=300)
    m = s["metrics"]
    # by hand: per-seed fractions 4/4, 3/4, 3/4; shares (0.5+0.5)/2, (0+1)/2, (1+0)/2 (oracle > rule at 0, 2)
    assert m["fraction_at_least_hb_reward_rule"]["mean"] == pytest.approx((1 + 0.75 + 0.75) / 3)
    assert m["fraction_at_least_hb_reward_rule"]["per_run"] == pytest.approx([1.0, 0.75, 0.75])
    assert m["oracle_share_over_hb_reward_rule"]["mean"] == pytest.approx(0.5)
    assert m["mean_reward"]["mean"] == pytest.approx(np.mean(seeds))
    f = m["fraction_at_least_hb_reward_rule"]
    # resamples mix seeds condition by condition, so the interval may reach below the worst seed
    assert 0.0 <= f["ci_low"] < f["mean"] <= f["ci_high"] <= 1.0
    o = m["oracle_share_over_hb_reward_rule"]
    assert o["ci_low"] <= o["mean"] <= o["ci_high"]
    assert 0.0 <= s["probability_of_improvement"]["hb_reward_rule"] <= 1.0
    assert s["conditions"][0]["learned_min"] == 1.0 and s["conditions"][0]["learned_max"] == 2.0
    # baselines must not depend on the training seed
    compare_report(tmp_path / "bad" / "compare.json", seeds[0], rule + 1.0, oracle)
    with pytest.raises(ValueError, match="differ"):
        aggregate_files([paths[0], tmp_path / "bad" / "compare.json"])
