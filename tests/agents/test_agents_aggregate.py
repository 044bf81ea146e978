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
