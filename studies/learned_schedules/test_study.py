"""The study's runner and summary: each setting trains with its preset, and the summary reads the seeds found."""

import json

import numpy as np
import pytest

pytest.importorskip("rliable")


def test_study_summary_reads_the_seeds_found(tmp_path, compare_report):
    from studies.learned_schedules.study import markdown_summary, summarize_setting

    rule, oracle = np.array([1.0, 0.0]), np.array([2.0, 1.0])
    for i, learned in enumerate((np.array([1.5, 0.5]), np.array([1.0, 1.0]), np.array([2.0, 0.0]))):
        compare_report(tmp_path / "A" / f"seed_{i}" / "compare" / "compare.json", learned, rule, oracle)
        (tmp_path / "A" / f"seed_{i}" / "train_time.txt").write_text("1.0 s for 8 steps\n")
    out = summarize_setting("A", tmp_path, reps=100)["compare"]
    assert out["n_runs"] == 3 and set(out["train_time"]) == {"seed_0", "seed_1", "seed_2"}
    assert (tmp_path / "A" / "summary_compare.json").exists()
    md = markdown_summary(out)
    assert "`fraction_at_least_hb_reward_rule`" in md and "| hb_reward_rule |" in md


def test_study_uses_each_settings_preset(tmp_path, monkeypatch):
    pytest.importorskip("stable_baselines3")
    import agents.compare
    import agents.training
    from studies.learned_schedules.study import run_seed

    seen = []
    monkeypatch.setattr(agents.training, "train", lambda env_id, preset, **kw: seen.append((env_id, preset)))
    monkeypatch.setattr(agents.compare, "compare", lambda *a, **kw: None)
    run_seed("B_residual", 0, tmp_path)
    run_seed("B", 0, tmp_path)
    run_seed("B_residual", 1, tmp_path, preset="study")
    run_seed("A", 0, tmp_path)
    assert seen == [("ChatteringMeasuredResidual-v0", "study_myopic"), ("ChatteringMeasured-v0", "study"),
                    ("ChatteringMeasuredResidual-v0", "study"), ("ChatteringResidual-v0", "study_asymmetric")]


def test_an_unknown_setting_is_refused(tmp_path):
    from studies.learned_schedules.study import summarize_setting

    with pytest.raises(ValueError, match="setting must be one of"):
        summarize_setting("C", tmp_path)


def test_the_published_summaries_are_what_the_committed_reports_give():
    """models/study's summary_compare.json of each setting holds the figures its seeds' reports give now."""
    from pathlib import Path

    from agents.aggregate import aggregate_files

    for setting in ("A", "B", "B_residual"):
        base = Path("models/study") / setting
        published = json.loads((base / "summary_compare.json").read_text())["metrics"]
        again = aggregate_files(sorted(base.glob("seed_*/compare/compare.json")), reps=2000)["metrics"]
        for key in ("mean_reward", "fraction_at_least_mu_star_rule", "fraction_at_least_hb_reward_rule"):
            for stat in ("mean", "ci_low", "ci_high"):
                assert again[key][stat] == pytest.approx(published[key][stat], abs=1e-12), (setting, key, stat)


def test_headline_is_the_published_summaries():
    """The front-page table's figures are those of models/study's summary_compare.json (A and B_residual)."""
    from pathlib import Path

    from studies.learned_schedules.study import HEADLINE, headline

    out = headline(reps=2000).splitlines()
    assert len(out) == 2 + len(HEADLINE)
    for row, setting in zip(out[2:], HEADLINE):
        m = json.loads((Path("models/study") / setting / "summary_compare.json").read_text())["metrics"]
        r = m["mean_reward"]
        assert f"{r['mean']:.3f} [{r['ci_low']:.3f}, {r['ci_high']:.3f}]" in row
        for ref in HEADLINE[setting][1]:
            f = m[f"fraction_at_least_{ref}"]
            assert f"{100 * f['mean']:.1f} [{100 * f['ci_low']:.1f}, {100 * f['ci_high']:.1f}] %" in row
