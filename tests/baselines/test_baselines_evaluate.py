"""Evaluation: determinism, same footing, the oracle's guarantee, the cache, reports and the CLI."""

import csv
import json
import math

import numpy as np
import pytest

from baselines import (RECORD_KEYS, OracleBudget, default_conditions, evaluate_policies, make_baselines, search_oracle,
                       write_report)
from baselines.policies import ConstantActionPolicy

CHEAP = OracleBudget(grid=3, fosmc_grid=3, maxfev=8, fosmc_maxfev=4, finalists=2)
CONDS = [{"mu": 1e-2, "alpha": 1.0, "Omega": 10.0}, {"mu": 1e-1, "alpha": 1.0, "Omega": 100.0}]
SHORT = {"max_episode_steps": 6}


@pytest.fixture(scope="module")
def oracle_records(tmp_path_factory):
    cache = tmp_path_factory.mktemp("oracle")
    pols = make_baselines(SHORT, cache_dir=cache, budget=CHEAP)
    return evaluate_policies(pols, CONDS, env_kwargs=SHORT, n_episodes=2, seed=5), cache


def test_default_conditions_are_the_paper_grid_plus_a_sweep_across_mu_star():
    conds = default_conditions()
    grid = {(c["mu"], c["Omega"]) for c in conds if c["set"] == "grid"}
    assert grid == {(mu, Om) for mu in (1e-3, 1e-2, 1e-1) for Om in (1.0, 10.0, 100.0)}
    sweep = sorted(c["mu"] for c in conds if c["set"] == "sweep")
    assert len(sweep) >= 8 and all(c["alpha"] == 1.0 for c in conds)
    assert any(m < 0.0125 for m in sweep) and any(0.0125 < m < 0.0192 for m in sweep) and any(m > 0.0192 for m in sweep)


def test_records_have_the_schema_and_the_oracle_beats_every_baseline(oracle_records):
    records, _ = oracle_records
    assert len(records) == len(CONDS) * len({r["policy"] for r in records}) and len(records) >= len(CONDS) * 8
    for r in records:
        assert set(RECORD_KEYS) <= set(r)
    for c in CONDS:
        rs = {r["policy"]: r for r in records if r["mu"] == c["mu"] and r["Omega"] == c["Omega"]}
        best_baseline = max(v["reward"] for k, v in rs.items() if k != "oracle")
        assert rs["oracle"]["reward"] >= best_baseline
        # the mu* rule is exactly one of the constant baselines on each condition (same footing)
        twin = "fosmc" if rs["mu_star_rule"]["controller"] == "fosmc" else "sta_hb_amplitude"
        assert rs["mu_star_rule"]["reward"] == rs[twin]["reward"]
        hb = rs["sta_hb_amplitude"]
        assert hb["k1"] == pytest.approx(2.127 * math.sqrt(hb["Delta"]), rel=1e-5)
        assert 0.2 < hb["amplitude"] / hb["hb_amplitude"] < 5  # simulated beside predicted, same order


def test_oracle_cache_hits_and_is_keyed_by_seed(oracle_records):
    records, cache = oracle_records
    files = sorted(cache.glob("oracle-*.json"))
    assert len(files) == len(CONDS)
    r = search_oracle(CONDS[0], env_kwargs=SHORT, seed=5, n_episodes=2, budget=CHEAP, cache_dir=cache)
    o = next(x for x in records if x["policy"] == "oracle" and x["mu"] == CONDS[0]["mu"])
    assert r["reward"] == o["reward"]
    # the mechanism of the guarantee: the search scored the baselines exactly as the evaluation did
    for name, value in r["baseline_rewards"].items():
        assert value == next(x["reward"] for x in records if x["policy"] == name and x["mu"] == CONDS[0]["mu"])
    assert len(list(cache.glob("oracle-*.json"))) == len(CONDS)  # a hit: no new file
    other = search_oracle(CONDS[0], env_kwargs=SHORT, seed=6, n_episodes=2, budget=OracleBudget(grid=2, fosmc_grid=2,
                          maxfev=0, fosmc_maxfev=0, finalists=1), cache_dir=False)
    assert other["key"] != r["key"]


def test_evaluation_is_deterministic_and_seeds_matter():
    pols = make_baselines(oracle=False)
    pick = {k: pols[k] for k in ("sta_classical", "fosmc")}
    a = evaluate_policies(pick, CONDS[:1], env_kwargs=SHORT, seed=1)
    b = evaluate_policies(pick, CONDS[:1], env_kwargs=SHORT, seed=1)
    c = evaluate_policies(pick, CONDS[:1], env_kwargs=SHORT, seed=2)
    assert a == b
    assert [r["reward"] for r in a] != [r["reward"] for r in c]


@pytest.mark.slow
def test_parallel_workers_give_the_same_records_as_one_process():
    pols = {"classical": make_baselines(oracle=False)["sta_classical"],
            "const": ConstantActionPolicy("const", "fosmc", [0.1])}
    conds = [dict(c, mu=m) for c in CONDS[:1] for m in (0.003, 0.03)]
    serial = evaluate_policies(pols, conds, env_kwargs=SHORT, seed=3)
    parallel = evaluate_policies(pols, conds, env_kwargs=SHORT, seed=3, n_jobs=2)
    assert serial == parallel


def test_each_episode_reward_is_recorded_in_seed_order():
    pick = {"fosmc": make_baselines(oracle=False)["fosmc"]}
    rec = evaluate_policies(pick, CONDS[:1], env_kwargs=SHORT, n_episodes=3, seed=4)[0]
    alone = [evaluate_policies(pick, CONDS[:1], env_kwargs=SHORT, n_episodes=1, seed=4 + e)[0]["reward"] for e in range(3)]
    assert rec["episode_rewards"] == pytest.approx(alone, rel=1e-12) and len(set(alone)) == 3
    assert rec["reward"] == pytest.approx(np.mean(rec["episode_rewards"]), rel=1e-12)


def test_the_oracle_searched_on_other_seeds_is_scored_out_of_sample(tmp_path):
    budget = OracleBudget(grid=2, fosmc_grid=2, maxfev=0, fosmc_maxfev=0, finalists=1)
    pols = make_baselines(SHORT, cache_dir=tmp_path, budget=budget)
    pols = {k: pols[k] for k in ("oracle", "sta_classical")}
    recs = evaluate_policies(pols, CONDS[:1], env_kwargs=SHORT, n_episodes=2, seed=0, search_seed=50,
                             search_episodes=3)
    (entry,) = [json.loads(p.read_text()) for p in tmp_path.glob("oracle-*.json")]
    assert (entry["seed"], entry["n_episodes"]) == (50, 3)  # searched on episodes 50-52 only
    o = next(r for r in recs if r["policy"] == "oracle")
    # scored on episodes 0-1 with the action found on 50-52: exactly that constant action's score there
    fixed = {"a": ConstantActionPolicy("a", entry["controller"], entry["action"])}
    again = evaluate_policies(fixed, CONDS[:1], env_kwargs=SHORT, n_episodes=2, seed=0, protocol="family")[0]
    assert o["episode_rewards"] == again["episode_rewards"] and o["reward"] != entry["reward"]
    with pytest.raises(ValueError, match="search_episodes"):
        evaluate_policies(pols, CONDS[:1], env_kwargs=SHORT, search_seed=5, search_episodes=0)


def test_a_saved_sb3_model_is_evaluated_by_path(tmp_path):
    from stable_baselines3 import PPO

    from chatter_gym.envs.sb3 import make_sb3_vec_env

    model = PPO("MlpPolicy", make_sb3_vec_env(2, seed=0, controller="fosmc"), n_steps=8, batch_size=8, seed=0)
    model.save(tmp_path / "ppo_fosmc")
    recs = evaluate_policies({"ppo": str(tmp_path / "ppo_fosmc.zip"), "raw": model}, CONDS[:1], env_kwargs=SHORT)
    assert [r["controller"] for r in recs] == ["fosmc", "fosmc"]  # inferred from the action space
    assert recs[0]["reward"] == pytest.approx(recs[1]["reward"], abs=1e-6)


def test_invalid_evaluation_arguments_raise():
    pols = {"x": ConstantActionPolicy("x", "sta", [0, 0])}
    with pytest.raises(ValueError, match="n_episodes"):
        evaluate_policies(pols, CONDS, n_episodes=0)
    with pytest.raises(ValueError, match="conditions"):
        evaluate_policies(pols, [{"mu": 0.01}])
    with pytest.raises(ValueError, match="policies"):
        evaluate_policies({}, CONDS)


def test_write_report_writes_every_file(oracle_records, tmp_path):
    records, _ = oracle_records
    paths = write_report(records, tmp_path / "rep")
    assert set(paths) == {"markdown", "csv", "json", "plot"} and all(p.stat().st_size > 0 for p in paths.values())
    with paths["csv"].open() as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == len(records) and rows[0]["policy"] == records[0]["policy"]
    assert len(json.loads(paths["json"].read_text())["records"]) == len(records)
    md = paths["markdown"].read_text()
    assert "| mu | alpha | Omega |" in md and "oracle" in md
    assert paths["plot"].read_bytes()[:4] == b"\x89PNG"
    with pytest.raises(ValueError, match="records"):
        write_report([], tmp_path / "empty")


def test_cli_json_schema(tmp_path, capsys):
    from chatter_gym.cli import main

    rc = main(["evaluate", "--conditions", "quick", "--policies", "sta_classical", "fosmc", "--n-jobs", "1",
               "--out", str(tmp_path), "--no-plot", "--json"])
    assert rc == 0
    out = json.loads(capsys.readouterr().out)
    assert set(out) == {"records", "report"} and len(out["records"]) == 2 * 3
    assert set(RECORD_KEYS) <= set(out["records"][0])
    assert set(out["report"]["paths"]) == {"markdown", "csv", "json"} and out["report"]["n_conditions"] == 3
    assert main(["evaluate", "--policies", "nope", "--out", str(tmp_path)]) == 2
    assert np.isfinite([r["reward"] for r in out["records"]]).all()


def test_hybrid_protocol_scores_every_design_after_the_same_warm_up(tmp_path):
    """protocol="hybrid": a FOSMC design is scored in the hybrid env (STA warm-up), lifted exactly;
    the oracle is searched under the same protocol, so it still beats every baseline."""
    from baselines.rollout import episode_rewards, run_episodes

    cond = [{"mu": 0.06, "alpha": 1.0, "Omega": 300.0}]  # mu*Omega = 18: the warm-up matters there
    pols = make_baselines(SHORT, cache_dir=tmp_path, budget=CHEAP)
    fam = {r["policy"]: r for r in evaluate_policies(pols, cond, env_kwargs=SHORT, seed=5)}
    hyb = {r["policy"]: r for r in evaluate_policies(pols, cond, env_kwargs=SHORT, seed=5, protocol="hybrid")}
    a_m = float(pols["fosmc"].predict(np.zeros(3))[0][0])
    steps = run_episodes(lambda obs: np.array([[-1.0, 0.0, 0.0, a_m]], np.float32), cond[0], controller="hybrid",
                         env_kwargs=SHORT, seeds=[5])
    assert hyb["fosmc"]["reward"] == float(episode_rewards(steps)[0])
    assert hyb["fosmc"]["reward"] != pytest.approx(fam["fosmc"]["reward"], abs=1e-3)  # the warm-up differs
    assert hyb["sta_classical"]["reward"] == fam["sta_classical"]["reward"]  # STA warm-up in both envs
    assert hyb["oracle"]["reward"] >= max(v["reward"] for k, v in hyb.items() if k != "oracle") - 1e-12
    with pytest.raises(ValueError, match="protocol"):
        evaluate_policies(pols, cond, env_kwargs=SHORT, protocol="same")
