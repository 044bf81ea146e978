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


def _record(reward, sta=1.0):
    # k1 = 2 sqrt(Delta), k2 = 1.1 Delta on STA steps, M = 1.1 delta on FOSMC steps (Delta = 10, delta = 1)
    return {"reward": reward, "amplitude": 1e-3, "power": 1e-2, "sta_fraction": sta, "Delta": 10.0, "delta": 1.0,
            "k1": sta * 2 * 10 ** 0.5, "k2": sta * 11.0, "M": (1 - sta) * 1.1}


def _report(sets, oracle=True):
    from agents.compare import report_summary

    rows = []
    for i, s in enumerate(sets):
        pol = {"learned": _record(1.0 + i, sta=0.5), "sta_hb_amplitude": _record(0.5), "sta_hb_power": _record(0.2),
               "mu_star_rule": _record(0.8 + i), "hb_reward_rule": _record(0.9 + i)}
        if oracle:
            pol["oracle"] = _record(1.5 + i, sta=0.0)
        rows.append({"mu": 0.01 * (i + 1), "alpha": 1.0, "Omega": 10.0, "set": s, "policies": pol})
    return {"model": "runs/demo", "env_kwargs": {}, "seed": 0, "n_episodes": 1, "protocol": "hybrid",
            "summary": report_summary(rows), "conditions": rows, "files": {}}


def test_compare_md_gives_the_summary_once_when_every_condition_is_inside(tmp_path):
    from agents.report import EXPLANATION, HELDOUT_TEXT, write_markdown

    md = write_markdown(_report(["between"] * 3), tmp_path / "compare.md").read_text()  # the demo's case
    assert md.count("3 held-out conditions") == 1 and md.count(HELDOUT_TEXT) == 1
    assert "**all held-out, every one inside the training ranges**" in md
    assert "outside the training ranges" not in md and "n/a" not in md
    assert md.count(EXPLANATION) == 1
    assert "| policy | mean reward |\n" in md  # one column of means, not three copies


def test_compare_md_splits_the_summary_where_both_sets_hold_conditions(tmp_path):
    from agents.report import write_markdown

    md = write_markdown(_report(["between", "between", "beyond"]), tmp_path / "compare.md").read_text()
    for label in ("**all held-out**", "**inside the training ranges**", "**outside the training ranges**"):
        assert md.count(label) == 1
    assert "| policy | mean reward (all) | (inside the training ranges) | (outside the training ranges) |" in md
    assert "n/a" not in md


def test_compare_md_without_the_oracle_has_no_oracle_columns(tmp_path):
    from agents.report import EXPLANATION, write_markdown

    md = write_markdown(_report(["between", "beyond"], oracle=False), tmp_path / "compare.md").read_text()
    assert "oracle" not in md and EXPLANATION not in md and "n/a" not in md


def test_the_printed_summary_says_what_the_oracle_and_its_headroom_are():
    from agents.report import EXPLANATION, HELDOUT_TEXT, summary_lines

    lines = summary_lines(_report(["between"] * 3)["summary"])
    assert lines[0] == f"3 held-out conditions ({HELDOUT_TEXT})"
    rule = next(line for line in lines if line.startswith("vs mu_star_rule (paper 000's rule"))
    # learned - rule = 0.2 on each, oracle - rule = 0.7: 0.2 / 0.7 of the gap
    assert "at least as good (within 0.01) on 100% of them" in rule
    assert "closes 0.29 of the gap from the rule to the oracle (pooled over the 3 conditions where the oracle" in rule
    assert lines[-1] == EXPLANATION and "best constant gains" in EXPLANATION and "headroom" in EXPLANATION
    assert EXPLANATION not in summary_lines(_report(["between"] * 3)["summary"], explain=False)


def test_the_schedule_plot_legend_counts_seeds(tmp_path, monkeypatch):
    import matplotlib.pyplot as plt

    from agents.schedule_plot import plot_schedule

    figures = []
    real_close = plt.close
    monkeypatch.setattr(plt, "close", lambda fig=None: (figures.append(fig), real_close(fig)))
    path = tmp_path / "compare.json"
    path.write_text(json.dumps(_report(["between"] * 3)))
    for paths, label in (([path], "learned (1 seed)"), ([path, path], "learned (2 seeds)")):
        plot_schedule(paths, tmp_path / "schedule.png")
        texts = [t.get_text() for t in figures[-1].axes[0].get_legend().get_texts()]
        assert label in texts


def test_compare_paired_scores_every_policy_on_the_same_episodes_and_the_oracle_on_others(tmp_path):
    """scoring="paired" on a committed model (setting A, seed 0): K episodes a cell, CRN, verdicts."""
    from agents.compare import compare, row_verdicts
    from agents.verdicts import SEARCH_SEED, class_fractions
    from baselines import OracleBudget

    run = "models/study/A/seed_0"
    conds = [{"set": "between", "mu": 3e-3, "alpha": 1.0, "Omega": 30.0},
             {"set": "random", "mu": 0.0260734, "alpha": 1.40277, "Omega": 65.2533}]
    budget = OracleBudget(grid=2, fosmc_grid=2, maxfev=0, fosmc_maxfev=0, finalists=1)
    rep = compare(run, conditions=conds, out_dir=tmp_path / "cmp", cache_dir=tmp_path / "oc", scoring="paired",
                  n_episodes=3, oracle_kwargs={"budget": budget}, table=False, plot=False)
    assert (rep["scoring"], rep["n_episodes"], rep["seed"]) == ("paired", 3, 0)
    assert (rep["search_seed"], rep["search_episodes"]) == (SEARCH_SEED, 3)
    entries = [json.loads(p.read_text()) for p in (tmp_path / "oc").glob("oracle-*.json")]
    assert len(entries) == 2 and {(e["seed"], e["n_episodes"]) for e in entries} == {(SEARCH_SEED, 3)}
    for row in rep["conditions"]:
        eps = {n: p["episode_rewards"] for n, p in row["policies"].items()}
        assert {len(e) for e in eps.values()} == {3}
        assert len(set(eps["mu_star_rule"])) == 3  # the episodes differ ...
        # ... and are the same episodes for every policy: each rule is exactly one of the constant designs
        twin = "fosmc" if row["policies"]["mu_star_rule"]["controller"] == "fosmc" else "sta_hb_amplitude"
        assert eps["mu_star_rule"] == eps[twin]
        assert set(row["verdicts"]) == {"mu_star_rule", "hb_reward_rule", "oracle", "both_rules"}
    v = row_verdicts(rep["conditions"])
    assert rep["summary"]["verdicts"]["both_rules"] == class_fractions(v["both_rules"])
    on_disk = json.loads((tmp_path / "cmp" / "compare.json").read_text())
    assert on_disk["summary"]["verdicts"] == rep["summary"]["verdicts"]
    assert "## Verdicts (3 paired episodes per cell, seeds 0..2" in (tmp_path / "cmp" / "compare.md").read_text()
    with pytest.raises(ValueError, match="must not meet"):  # refused before any work
        compare(run, conditions=conds, out_dir=tmp_path / "bad", scoring="paired", n_episodes=3, seed=SEARCH_SEED - 1)
    with pytest.raises(ValueError, match="scoring must be one of"):
        compare(run, conditions=conds, out_dir=tmp_path / "bad", scoring="one")
    assert not (tmp_path / "bad").exists()
