"""oracle_table's refinement (issue 29): at least each rule's design at its knots, and no drop
below the rules between two grid points where the family and the best FOSMC gain change."""

import math
import warnings

import numpy as np
import pytest

from baselines import OracleBudget, evaluate_policies, make_baselines
from baselines import table as table_mod
from baselines.rollout import episode_rewards, protocol_env, run_episodes
from baselines.table import TABLE_SEED, OracleTablePolicy, condition_at

CHEAP = OracleBudget(grid=3, fosmc_grid=3, maxfev=0, fosmc_maxfev=4, finalists=1)
#: The study's action box around the window of the issue: x = mu*Omega in 0.18-0.50, where FOSMC
#: m = 1.1 (both rules' choice) peaks just below its cliff at x = 0.3305 and the best gain moves up.
WINDOW = {"c2_range": (1.1, 8.0), "m_range": (1.1, 8.0), "mu_range": [0.01, 0.01], "Omega_range": [18.0, 50.0],
          "max_episode_steps": 4}
XS = (0.26, 0.28, 0.30, 0.31, 0.33)


def _table(**kw):
    return OracleTablePolicy(WINDOW, n_points=2, budget=CHEAP, cache_dir=False, protocol="hybrid", **kw)


def _reward(family, action, condition, seeds):
    controller, act = protocol_env(family, lambda obs: np.tile(np.asarray(action, np.float32), (len(seeds), 1)),
                                   "hybrid")
    steps = run_episodes(act, condition, controller=controller, env_kwargs=WINDOW, seeds=seeds)
    return float(episode_rewards(steps).mean())


@pytest.fixture(scope="module")
def tables():
    return _table(refine=False, name="grid"), _table(name="refined")


def test_every_knot_scores_at_least_each_rules_design_on_the_tables_seeds(tables):
    _, table = tables
    assert len(table.knots) > 2 and {k["source"] for k in table.knots} == {"grid", "refined"}
    seeds = [TABLE_SEED + e for e in range(table.n_episodes)]
    rules = make_baselines(WINDOW, oracle=False)
    for k in table.knots:
        c = k["condition"]
        assert c["mu"] * c["Omega"] == pytest.approx(k["x"], rel=1e-9)
        assert c == pytest.approx(condition_at(k["x"], WINDOW["mu_range"], WINDOW["Omega_range"]), rel=1e-9)
        mine = _reward(k["controller"], k["action"], c, seeds)
        assert mine == pytest.approx(k["reward"], abs=1e-9)  # the knot's recorded reward is its score
        for name in ("mu_star_rule", "hb_reward_rule"):
            p = rules[name].for_condition(c)
            assert mine >= _reward(p.controller, p.action, c, seeds) - 1e-9, (k, name)


def test_the_refined_table_does_not_drop_below_the_rules_between_grid_points(tables):
    grid, refined = tables
    rules = make_baselines(WINDOW, oracle=False)
    pols = {"mu_star_rule": rules["mu_star_rule"], "hb_reward_rule": rules["hb_reward_rule"], "grid": grid,
            "refined": refined}
    recs = evaluate_policies(pols, [{"mu": 0.01, "Omega": x / 0.01} for x in XS], env_kwargs=WINDOW, n_episodes=4,
                             seed=0, protocol="hybrid")  # the evaluation's seeds, not the table's
    r = {(q["policy"], round(q["mu"] * q["Omega"], 4)): q["reward"] for q in recs}
    for x in XS:
        best_rule = max(r["mu_star_rule", x], r["hb_reward_rule", x])
        assert r["grid", x] < best_rule - 0.5  # the drop of the grid alone (issue 29: -0.10 to 0.37 vs 1.06-1.48)
        assert r["refined", x] >= best_rule - table_mod.REFINE_TOL, x


def test_at_a_knot_the_table_returns_the_knots_action(tables):
    _, table = tables
    for k in table.knots:
        family, action = table.family_action(k["x"])
        assert family == k["controller"]
        np.testing.assert_allclose(action, k["action"], atol=1e-9)
    checks = table.refinement
    # only a check that lost by more than the tolerance is refined (a knot) or left unresolved
    assert checks and all(c["loss"] > table.tol for c in checks if c["knot"] or c["unresolved"])
    assert any(c["knot"] for c in checks)  # the knots came from failed checks


def test_the_refinement_is_cached_and_a_bad_file_is_recomputed(tmp_path, monkeypatch):
    first = OracleTablePolicy(WINDOW, n_points=2, budget=CHEAP, cache_dir=tmp_path, protocol="hybrid")
    files = list(tmp_path.glob("table-*.json"))
    assert len(files) == 1

    def boom(self):
        raise AssertionError("recomputed")

    monkeypatch.setattr(OracleTablePolicy, "_refine", boom)
    again = OracleTablePolicy(WINDOW, n_points=2, budget=CHEAP, cache_dir=tmp_path, protocol="hybrid")
    assert [k["action"] for k in again.knots] == [k["action"] for k in first.knots]
    files[0].write_text('{"key": "x"}')
    with pytest.raises(AssertionError, match="recomputed"), warnings.catch_warnings(record=True) as w:
        warnings.simplefilter("always")
        OracleTablePolicy(WINDOW, n_points=2, budget=CHEAP, cache_dir=tmp_path, protocol="hybrid")
    assert any("oracle_table refinement: ignoring the corrupt entry" in str(m.message) and str(files[0]) in str(m.message)
               for m in w)


@pytest.mark.parametrize("kw, name", [({"check_step": 0.0}, "check_step"), ({"min_step": -1.0}, "min_step"),
                                      ({"tol": math.nan}, "tol"), ({"refine": "yes"}, "refine"),
                                      ({"n_episodes": 0}, "n_episodes"), ({"seed": -1}, "seed")])
def test_bad_arguments_are_refused_by_name(kw, name):
    with pytest.raises(ValueError, match=name):
        OracleTablePolicy(WINDOW, n_points=2, budget=CHEAP, cache_dir=False, **kw)
