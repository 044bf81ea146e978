"""The paired protocol's study tools: the spread that chooses K, and the 'before' table with its probes."""

import json

import numpy as np
import pytest

from studies.learned_schedules import protocol


def _row(i, learned, refs):
    pol = {"learned": learned, **refs}
    pol.setdefault("sta_hb_amplitude", [0.0] * len(learned))
    pol.setdefault("sta_hb_power", [-1.0] * len(learned))
    return {"mu": 0.01 * (i + 1), "alpha": 1.0, "Omega": 10.0, "set": "between",
            "policies": {n: {"reward": float(np.mean(e)), "episode_rewards": [float(x) for x in e]}
                         for n, e in pol.items()}}


def test_the_spread_is_the_sd_of_the_per_episode_difference_over_cells_that_differ():
    # cell 0: d = (0.01, 0.03, 0.01, 0.03), sd = 0.01155; cell 1: d = 0 on every episode (the rule's own design)
    ref = [1.0, 2.0, 0.5, 1.5]
    rows = [_row(0, [r + d for r, d in zip(ref, (0.01, 0.03, 0.01, 0.03))], {"mu_star_rule": ref}),
            _row(1, list(ref), {"mu_star_rule": ref})]
    st = protocol.spread_stats([{"conditions": rows, "n_episodes": 4}], ks=(4, 16), tol=0.01)["mu_star_rule"]
    sd = np.std([0.01, 0.03, 0.01, 0.03], ddof=1)
    assert (st["n_differ"], st["n_identical"]) == (1, 1)
    assert st["sd_q50"] == pytest.approx(sd) and st["sd_max"] == pytest.approx(sd)
    assert st["K_q50"] == 6  # (1.96 * 1.155)^2 = 5.1
    assert st["within_tol_K4"] == 0.0 and st["within_tol_K16"] == 1.0  # h = 0.0113 and 0.0057


def _write(path, rows, **extra):
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"model": str(path.parent), "scoring": "paired", "n_episodes": 2, "conditions": rows,
                                **extra}))


def test_the_before_table_counts_a_flip_under_a_probe_as_undecided(tmp_path):
    rule = [0.5, 0.5]
    for seed in (0, 1):
        run = tmp_path / "A" / f"seed_{seed}"
        on_line = [r - 0.01 for r in rule]  # at least as good, with equality: one ulp lower it is not
        base = [_row(0, on_line, {"mu_star_rule": rule, "hb_reward_rule": rule}),
                _row(1, [0.7, 0.72], {"mu_star_rule": rule, "hb_reward_rule": rule})]
        _write(run / "paired_grid" / "compare.json", base)
        _write(run / "paired_grid_ulp_up" / "compare.json", base)
        down = [_row(0, list(np.nextafter(on_line, -np.inf)), {"mu_star_rule": rule, "hb_reward_rule": rule}), base[1]]
        _write(run / "paired_grid_ulp_down" / "compare.json", down)
    s = protocol.set_summary("A", "grid", tmp_path, reps=50)
    v = s["verdicts"]
    assert v["mu_star_rule"]["undecided"]["mean"] == 0.5 and v["both_rules"]["undecided"]["mean"] == 0.5
    assert v["mu_star_rule"]["at_least"]["mean"] == 0.5 and v["mu_star_rule"]["better"]["mean"] == 0.5
    assert s["scoring"] == "paired" and s["n_probes"] == [2, 2]
    table = protocol.before_table(tmp_path, reps=50)
    # learned mean: (0.49 + 0.71) / 2 = 0.6; the rules' 0.5; both rules: half the cells undecided
    assert "| A, grid (2 x 2) | 0.600 [0.600, 0.600] | hb_reward_rule | 0.500 | 50 [50, 50] |" in table
    assert "|  |  | both_rules |  | 50 [50, 50] | 50 [50, 50] | 0 [0, 0] | 50 [50, 50] |" in table
    assert "reports scored elsewhere or unrecorded" in table  # these record no platform
    assert "B_residual" not in table  # a setting without reports is left out
    (tmp_path / "A" / "seed_1" / "paired_grid_ulp_down" / "compare.json").unlink()
    with pytest.raises(ValueError, match="at least 2"):  # a seed without all its probes is left out: one remains
        protocol.set_summary("A", "grid", tmp_path, reps=50)
    with pytest.raises(ValueError, match="no paired reports"):
        protocol.set_summary("A", "random", tmp_path)


def test_the_oracle_optimism_reads_the_search_from_the_cache_and_the_score_from_the_report(tmp_path):
    from baselines.oracle import oracle_request
    from baselines.oracle_cache import write_cached_oracle
    from baselines.policies import CONSTANT_BASELINES

    cond = {"mu": 0.01, "alpha": 1.0, "Omega": 10.0}
    key, payload = oracle_request(cond, env_kwargs={"max_episode_steps": 20}, seed=100_000, n_episodes=2,
                                  protocol="hybrid")
    base_in = {n: 1.0 + 0.1 * i for i, n in enumerate(CONSTANT_BASELINES)}  # best 1.4 on the search episodes
    write_cached_oracle({**payload, "key": key, "controller": "fosmc", "action": [0.3], "reward": 1.5, "c1": None,
                         "c2": None, "m": 1.2, "baseline_rewards": base_in, "n_evaluations": 9, "seconds": 0.1}, tmp_path)
    pols = {n: [1.0, 1.2] for n in CONSTANT_BASELINES}  # best 1.1 on the scoring episodes
    pols["oracle"] = [1.0, 1.1]  # 1.05: out of sample, below the best constant design
    row = _row(0, [1.0, 1.0], pols)
    row.update(mu=0.01, Omega=10.0)
    path = tmp_path / "A" / "seed_0" / "paired_grid" / "compare.json"
    _write(path, [row], env_kwargs={}, search_seed=100_000, search_episodes=2, protocol="hybrid", episode_steps=20)
    st = protocol.oracle_optimism([path, path], tmp_path)  # a cell is counted once
    assert st["n_cells"] == 1
    assert st["headroom_in_sample"] == pytest.approx(0.1) and st["headroom_out_of_sample"] == pytest.approx(-0.05)
    assert st["below_best_constant_out_of_sample"] == 1
    with pytest.raises(ValueError, match="no paired report"):
        protocol.oracle_optimism([path], tmp_path / "empty")


def test_losses_lists_each_worse_cell_with_its_seeds_sorted_by_x(tmp_path):
    def verdict(mean, worse):
        return {"mean": mean, "ci_low": mean - 0.01, "ci_high": mean + 0.01, "at_least": not worse, "better": False,
                "worse": worse}

    for seed, (m_far, m_near) in enumerate([(-0.05, 0.0), (-0.04, -0.03)]):
        conds = [{"mu": 0.1, "Omega": 10.0, "verdicts": {"mu_star_rule": verdict(m_far, True)}},
                 {"mu": 0.01, "Omega": 1.0, "verdicts": {"mu_star_rule": verdict(m_near, m_near < -0.01)}}]
        path = tmp_path / "A" / f"seed_{seed}" / "paired_grid" / "compare.json"
        path.parent.mkdir(parents=True)
        path.write_text(json.dumps({"conditions": conds}))
    cells = protocol.losses("A", "grid", "mu_star_rule", tmp_path)
    assert [(c["x"], c["seeds"]) for c in cells] == [(pytest.approx(0.01), [(1, -0.03)]),
                                                      (pytest.approx(1.0), [(0, -0.05), (1, -0.04)])]
    assert protocol.losses("A", "random", "mu_star_rule", tmp_path) == []
