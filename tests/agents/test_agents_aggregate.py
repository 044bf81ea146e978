"""Aggregation of several runs: the stratified bootstrap and the summary over runs."""

import numpy as np
import pytest

from agents.aggregate import aggregate_reports, physics_note, physics_status, stratified_bootstrap_ci


def test_bootstrap_resamples_runs_within_each_task():
    m = np.array([[0.0, 10.0], [1.0, 10.0], [2.0, 10.0]])
    point, lo, hi = stratified_bootstrap_ci(m, lambda x: float(x[:, 1].std()), reps=200)
    assert (point[0], lo[0], hi[0]) == (0.0, 0.0, 0.0)  # a column never mixes with another
    point, lo, hi = stratified_bootstrap_ci(m, lambda x: [x[:, 0].mean(), x[:, 0].max()], reps=2000, seed=1)
    assert point.tolist() == [1.0, 2.0] and 0.0 <= lo[0] < 1.0 < hi[0] <= 2.0 and lo[1] <= 2.0 == hi[1]
    a, b = (stratified_bootstrap_ci(m, np.mean, reps=300, seed=1) for _ in range(2))
    assert all(np.array_equal(x, y) for x, y in zip(a, b))
    with pytest.raises(ValueError, match="scores"):
        stratified_bootstrap_ci(np.ones(3), np.mean)


def test_bootstrap_of_an_undefined_statistic_is_nan_without_a_warning():
    import warnings

    m = np.array([[0.0, 1.0], [1.0, 2.0], [2.0, 4.0]])
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # numpy's all-NaN RuntimeWarning would raise here
        point, lo, hi = stratified_bootstrap_ci(m, lambda x: [np.nan, x[:, 1].mean()], reps=500, seed=2)
    assert np.isnan(point[0]) and np.isnan(lo[0]) and np.isnan(hi[0])
    _, lo_ref, hi_ref = stratified_bootstrap_ci(m, lambda x: [x[:, 1].mean()], reps=500, seed=2)
    assert (lo[1], hi[1]) == (lo_ref[0], hi_ref[0])  # the defined entry's interval is unchanged


def _report(model, learned, hb=(0.0, 0.0, 0.0), oracle=(1.0, 1.0, 1.0)):
    conds = []
    for i, r in enumerate(learned):
        pol = {"learned": {"reward": r}, "sta_hb_amplitude": {"reward": hb[i]}, "sta_hb_power": {"reward": hb[i] - 1},
               "mu_star_rule": {"reward": 0.5}, "oracle": {"reward": oracle[i]}}
        conds.append({"mu": 0.01 * (i + 1), "alpha": 1.0, "Omega": 10.0, "policies": pol})
    return {"model": model, "conditions": conds}


def test_aggregate_over_runs():
    reps = [_report("a", [0.5, -0.5, 1.0]), _report("b", [1.0, 0.5, 0.0])]
    agg = aggregate_reports(reps, reps=500)
    m = agg["metrics"]
    assert m["fraction_at_least_hb"]["per_run"] == pytest.approx([2 / 3, 1.0])
    assert m["mean_reward"]["mean"] == pytest.approx(2.5 / 6)
    assert m["oracle_share"]["per_run"] == pytest.approx([1 / 3, 1.5 / 3])
    assert m["oracle_share"]["mean"] == pytest.approx((1 / 3 + 1.5 / 3) / 2)  # agents.compare.summarize's, per run
    assert m["median_improvement_over_hb"]["per_run"] == pytest.approx([0.5, 0.5])
    for s in m.values():
        assert s["ci_low"] <= s["ci_high"]
    with pytest.raises(ValueError, match="baselines"):
        aggregate_reports([reps[0], _report("c", [0.0, 0.0, 0.0], hb=(0.1, 0.0, 0.0))])
    with pytest.raises(ValueError, match="at least 2"):
        aggregate_reports(reps[:1])


def test_reports_scored_by_other_physics_code_are_flagged():
    from baselines.oracle import physics_fingerprint

    now = physics_fingerprint()
    reps = [{"model": "a", "physics": now}, {"model": "b", "physics": "0123456789abcdef"}, {"model": "c"}]
    st = physics_status(reps)
    assert st == {"current": now, "other": ["b"], "unrecorded": ["c"]}
    note = physics_note(st)
    assert "1 report(s)" in note and "(b)" in note and "rescore" in note
    assert physics_note(physics_status(reps[:1] + reps[2:])) is None  # current or unrecorded only: silent


def test_reports_scored_on_another_machine_are_flagged():
    """The platform record is JSON data of this machine; a report recording another CPU, or numpy's exp
    dispatched to another SIMD level, is named in the note (agents/provenance.py)."""
    import json

    from agents.provenance import platform_note, platform_record, platform_status

    now = platform_record()
    assert json.loads(json.dumps(now)) == now and now["cpu"] and now["numpy"]
    elsewhere = {**now, "cpu": "skylake-avx512", "numpy_exp": "X86_V4"}
    reps = [{"model": "a", "platform": now}, {"model": "b", "platform": elsewhere}, {"model": "c"}]
    st = platform_status(reps)
    assert st == {"current": now, "other": ["b"], "unrecorded": ["c"]}
    assert "1 report(s)" in platform_note(st) and "(b)" in platform_note(st)
    assert platform_note(platform_status(reps[:1] + reps[2:])) is None


def _paired(model, learned, rule):
    """A paired report: rows with the per-episode rewards of the learned schedule and both rules."""
    rows = []
    for i, (le, ru) in enumerate(zip(learned, rule)):
        pol = {n: {"reward": float(np.mean(e)), "episode_rewards": [float(x) for x in e]}
               for n, e in (("learned", le), ("mu_star_rule", ru), ("hb_reward_rule", ru), ("sta_hb_amplitude", ru),
                            ("sta_hb_power", [x - 1 for x in ru]))}
        rows.append({"mu": 0.01 * (i + 1), "alpha": 1.0, "Omega": 10.0, "set": "between", "policies": pol})
    return {"model": model, "scoring": "paired", "n_episodes": len(learned[0]), "conditions": rows}


def test_aggregate_files_gives_the_verdict_fractions_over_runs_with_the_probes(tmp_path):
    import json

    from agents.aggregate import aggregate_files

    rule = [[0.5, 0.6, 0.4], [1.0, 1.1, 0.9], [2.0, 2.0, 2.0]]
    # run a: better, worse, at least as good (a tie); run b: better, better, worse
    a = _paired("a", [[0.6, 0.7, 0.5], [0.9, 1.0, 0.8], [2.0, 2.0, 2.0]], rule)
    b = _paired("b", [[0.6, 0.7, 0.5], [1.1, 1.2, 1.0], [1.9, 1.9, 1.9]], rule)
    flip = _paired("a", [[0.6, 0.7, 0.5], [0.9, 1.0, 0.8], [1.98, 1.98, 1.98]], rule)  # cell 2 now worse
    paths = {}
    for name, rep in (("a", a), ("b", b), ("flip", flip)):
        paths[name] = tmp_path / f"{name}.json"
        paths[name].write_text(json.dumps(rep))
    agg = aggregate_files([paths["a"], paths["b"]], probe_paths=[[paths["flip"]], [paths["b"]]], reps=200)
    v = agg["verdicts"]["mu_star_rule"]
    assert agg["scoring"] == "paired" and agg["n_probes"] == [1, 1]
    assert v["better"]["per_run"] == pytest.approx([1 / 3, 2 / 3])
    assert v["worse"]["per_run"] == pytest.approx([1 / 3, 1 / 3])
    assert v["at_least"]["per_run"] == pytest.approx([1 / 3, 2 / 3])  # run a's tie is undecided under its probe
    assert v["undecided"]["per_run"] == pytest.approx([1 / 3, 0.0]) and v["undecided"]["mean"] == pytest.approx(1 / 6)
    assert v["better"]["mean"] == pytest.approx(0.5) and v["better"]["ci_low"] <= 0.5 <= v["better"]["ci_high"]
    assert agg["verdicts"]["both_rules"]["at_least"]["per_run"] == v["at_least"]["per_run"]  # the two rules coincide
    assert "| mu_star_rule | 0.500 [" in agg["markdown"]
    with pytest.raises(ValueError, match="one list per report"):
        aggregate_files([paths["a"], paths["b"]], probe_paths=[[paths["flip"]]])
    legacy = tmp_path / "legacy.json"
    legacy.write_text(json.dumps({k: v for k, v in a.items() if k != "scoring"}))
    with pytest.raises(ValueError, match="different protocols"):
        aggregate_files([paths["a"], legacy])
    other = tmp_path / "other.json"
    other.write_text(json.dumps({**flip, "conditions": flip["conditions"][::-1]}))
    with pytest.raises(ValueError, match="rescore its report's conditions"):
        aggregate_files([paths["a"], paths["b"]], probe_paths=[[other], [paths["b"]]])
