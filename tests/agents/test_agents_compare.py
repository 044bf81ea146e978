"""``agents.compare``: the report of a tiny model is complete; the summary means what it says."""

import json
import math

import pytest

pytest.importorskip("stable_baselines3")

from agents.compare import POLICY_ORDER, heldout_conditions, summarize  # noqa: E402
from agents.rules import RULE_KEYS  # noqa: E402

SUMMARY_KEYS = ("fraction_at_least_hb", "median_improvement_over_hb", "oracle_share", "mean_reward")


def _row(**rewards):
    return {"mu": 0.01, "alpha": 1.0, "Omega": 10.0, "set": "between",
            "policies": {n: {"reward": rewards.get(n, -5.0)} for n in POLICY_ORDER}}


def test_summary_definitions_by_hand():
    rows = [_row(learned=1.0, sta_hb_amplitude=0.5, sta_hb_power=0.0, oracle=1.5),   # +0.5 of +1.0
            _row(learned=0.0, sta_hb_amplitude=0.2, sta_hb_power=0.4, oracle=0.6),   # -0.4 of +0.2
            _row(learned=2.0, sta_hb_amplitude=1.0, sta_hb_power=0.0, oracle=1.0)]   # oracle = hb: left out
    s = summarize(rows)
    assert s["fraction_at_least_hb"] == pytest.approx(2 / 3)
    assert s["median_improvement_over_hb"] == pytest.approx(0.5)
    assert s["oracle_share"] == pytest.approx((0.5 - 0.4) / (1.0 + 0.2))
    assert s["oracle_share_median"] == pytest.approx((0.5 + -2.0) / 2)
    assert s["n_oracle_above_hb"] == 2
    assert s["mean_reward"]["learned"] == pytest.approx(1.0)
    assert set(s["mean_reward"]) == set(POLICY_ORDER)


def test_heldout_grid_is_off_the_training_samples():
    conds = heldout_conditions()
    assert len(conds) == 25 and sum(c["set"] == "between" for c in conds) == 9
    # the reward depends on the condition through mu * Omega: every grid point is a distinct experiment
    prods = sorted(math.log10(c["mu"] * c["Omega"]) for c in conds)
    assert min(b - a for a, b in zip(prods, prods[1:])) > 0.04
    assert any(c["mu"] < 1e-3 for c in conds) and any(c["Omega"] > 100 for c in conds)


@pytest.mark.slow
def test_compare_tiny_model_writes_complete_report(tmp_path):
    from agents.compare import compare
    from agents.training import train
    from baselines import OracleBudget

    run = tmp_path / "run"
    train(preset="tiny", timesteps=128, n_envs=2, seed=0, out_dir=run, eval_freq=0,
          hyperparams={"n_steps": 32, "batch_size": 32, "n_epochs": 1, "checkpoint_freq": 0})
    conds = [{"set": "between", "mu": 0.015, "alpha": 1.0, "Omega": 12.0},
             {"set": "beyond", "mu": 0.2, "alpha": 1.0, "Omega": 300.0}]
    budget = OracleBudget(grid=2, fosmc_grid=2, maxfev=0, fosmc_maxfev=0, finalists=1)
    rep = compare(run, conditions=conds, out_dir=tmp_path / "cmp", cache_dir=tmp_path / "oc",
                  oracle_kwargs={"budget": budget}, table=False)
    for k in SUMMARY_KEYS + RULE_KEYS:
        assert k in rep["summary"]
    # hb_identify is setting B's (measured observation); oracle_table left out here (table=False)
    expected = set(POLICY_ORDER) - {"hb_identify", "oracle_table"}
    assert set(rep["summary"]["mean_reward"]) == expected
    assert rep["summary"]["n_conditions"] == 2 and rep["summary"]["in_range"]["n_conditions"] == 1
    on_disk = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert on_disk["summary"]["mean_reward"] == pytest.approx(rep["summary"]["mean_reward"])
    from baselines.oracle import physics_fingerprint

    assert on_disk["physics"] == physics_fingerprint()  # which simulator scored it
    from agents.provenance import platform_record

    assert on_disk["platform"] == platform_record()  # and on which machine
    md = (tmp_path / "cmp" / "compare.md").read_text()
    for heading in ("## Summary", "## Reward per step", "## Amplitude", "## Power", "## Learned gains"):
        assert heading in md
    assert md.count("| beyond | 0.2 | 300 |") == 3  # the condition in each of the three tables
    assert (tmp_path / "cmp" / "gains.png").stat().st_size > 10_000
    for row in rep["conditions"]:
        assert set(row["policies"]) == expected
        assert all(math.isfinite(r["reward"]) for r in row["policies"].values())
