"""Setting A's oracle table, kept beside the study's reports (``models/study_v2/A/oracle_table/``),
against both rules on the cells of issue 29; and the command that keeps it (``protocol table``)."""

import json
import shutil
import warnings
from pathlib import Path

import pytest

from baselines import OracleBudget, evaluate_policies, make_baselines
import baselines.table as table_mod
from baselines.table import table_conditions
from studies.learned_schedules import protocol

ROOT = Path(__file__).resolve().parents[2] / "models" / "study_v2"
#: x = mu Omega at mu = 0.01 where the grid alone dropped below the rules (issue 29: -0.10 to 0.37
#: against 1.06-1.48): FOSMC m = 1.1, both rules' choice, peaks just below its cliff at x = 0.3305.
XS = (0.26, 0.28, 0.30, 0.31, 0.33)


@pytest.mark.slow
def test_the_studys_table_is_at_least_the_rules_on_the_issues_cells(tmp_path):
    """The table the paired reports of setting A score, from the files the study keeps (a copy: the
    code's searches and refinement when those are of other physics, minutes of one core, with a
    warning naming the command that refreshes them), on 8 evaluation episodes per cell."""
    kept = ROOT / "A" / protocol.TABLE_DIR
    cache = tmp_path / "cache"
    shutil.copytree(kept, cache)
    before = {p.name for p in cache.iterdir()}
    table = protocol.setting_table("A", ROOT, cache_dir=cache)
    if {p.name for p in cache.iterdir()} - before:
        warnings.warn(f"{kept} is of other physics than this code's: the table was searched again; refresh it "
                      f"with 'python -m studies.learned_schedules.protocol table --setting A --root {ROOT}'",
                      stacklevel=1)
    kw, scoring_protocol = protocol.setting_scoring("A", ROOT)
    rules = make_baselines(kw, oracle=False)
    pols = {"mu_star_rule": rules["mu_star_rule"], "hb_reward_rule": rules["hb_reward_rule"], "oracle_table": table}
    recs = evaluate_policies(pols, [{"mu": 0.01, "Omega": x / 0.01} for x in XS], env_kwargs=kw, n_episodes=8,
                             seed=0, protocol=scoring_protocol)
    r = {(q["policy"], round(q["mu"] * q["Omega"], 4)): q["reward"] for q in recs}
    for x in XS:
        assert r["oracle_table", x] >= max(r["mu_star_rule", x], r["hb_reward_rule", x]) - 0.01, x


def test_the_kept_table_is_the_reports_table():
    """The kept files are one table, of the physics the reports were scored with: its grid's 16
    searches (the conditions of the report's ranges) and the refinement's, and one refinement record."""
    files = sorted((ROOT / "A" / protocol.TABLE_DIR).glob("*.json"))
    tables = [json.loads(p.read_text()) for p in files if p.name.startswith("table-")]
    searches = [json.loads(p.read_text()) for p in files if p.name.startswith("oracle-")]
    report = protocol.seed0_report("A", ROOT)
    assert len(tables) == 1 and len(searches) >= 16
    assert {e["physics"] for e in searches} == {report["physics"]}
    assert {e["protocol"] for e in searches} == {report["protocol"]}
    knots = tables[0]["knots"]
    assert {k["source"] for k in knots} == {"grid", "refined"}
    assert [k["x"] for k in knots] == sorted(k["x"] for k in knots)
    grid = [k["condition"] for k in knots if k["source"] == "grid"]
    env = report["env_kwargs"]
    expected = table_conditions(env["mu_range"], env["Omega_range"])
    assert len(grid) == len(expected) == 16
    for got, want in zip(grid, expected):
        assert got == pytest.approx(want, rel=1e-9)  # a search keeps its condition to 10 digits


def test_refresh_rebuilds_the_kept_table_for_this_code(tmp_path):
    """``refresh_table`` replaces the directory with what this code's table reads: a file of other
    physics is dropped; a second build from the kept files searches nothing."""
    (tmp_path / "A" / "seed_0" / "paired_grid").mkdir(parents=True)
    shutil.copy(ROOT / "A" / "seed_0" / "paired_grid" / "compare.json", tmp_path / "A" / "seed_0" / "paired_grid")
    stale = tmp_path / "A" / protocol.TABLE_DIR / "oracle-0000.json"
    stale.parent.mkdir()
    stale.write_text("{}")
    cheap = {"n_points": 2, "budget": OracleBudget(grid=3, fosmc_grid=3, maxfev=0, fosmc_maxfev=4, finalists=1),
             "refine": False}
    dest = protocol.refresh_table("A", tmp_path, **cheap)
    names = sorted(p.name for p in dest.iterdir())
    assert not stale.exists() and len(names) == 2 and all(n.startswith("oracle-") for n in names)
    def no_search(*a, **k):
        raise AssertionError("searched again")

    with pytest.MonkeyPatch.context() as m:
        m.setattr(table_mod, "compute_oracle", no_search)
        again = protocol.setting_table("A", tmp_path, cache_dir=dest, **cheap)
    assert len(again.entries) == 2
