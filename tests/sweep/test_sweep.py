"""Sweeps without Ray: spec validation, the task, resuming after an interruption, the heatmap."""

import json

import pytest

from chatter_gym.sweep import heatmap, load_spec, parse_spec, read_log, run_sweep
from chatter_gym.sweep.store import ResultLog

SPEC = {"name": "tiny", "compute": ["simulate", "hb"],
        "studies": [{"name": "s", "fixed": {"mu": 0.01, "controller": "sta", "c2": 1.1},
                     "grid": {"disturbed": [False, True], "c1": [1.5, 2.5], "mu_Omega": [0.05, 0.5]}}]}


def test_spec_expands_the_grid_in_order():
    spec = parse_spec(SPEC)
    assert len(spec.tasks) == 8 and len({t.key for t in spec.tasks}) == 8
    assert [t.params["mu_Omega"] for t in spec.tasks[:2]] == [0.05, 0.5]  # last axis fastest
    assert spec.tasks[0].params["disturbed"] is False and spec.tasks[-1].params["disturbed"] is True
    assert parse_spec(SPEC).tasks == spec.tasks  # keys are a function of the spec


@pytest.mark.parametrize("bad, match", [
    ({"compute": ["simulate", "fft"]}, "compute"),
    ({"studies": [{"name": "s", "grid": {"mu": [0.01, 0.01]}}]}, "the same point"),
    ({"studies": [{"name": "s", "grid": {"mu": [0.01], "colour": [1]}}]}, "unknown parameters"),
    ({"studies": [{"name": "s", "grid": {"mu": [-0.01]}}]}, "mu must be > 0"),
    ({"studies": [{"name": "s", "grid": {"mu": {"geomspace": [1, 2, 3]}}}]}, "linspace"),
    ({"studies": [{"name": "s", "fixed": {"controller": "pid"}, "grid": {"mu": [0.01]}}]}, "controller must be"),
    ({"compute": ["oracle"], "studies": [{"name": "s", "fixed": {"actuator_order": 3}, "grid": {"mu": [0.01]}}]},
     "oracle: only paper 000"),
])
def test_bad_spec_is_a_clear_error(bad, match):
    with pytest.raises(ValueError, match=match):
        parse_spec({**SPEC, **bad})


def test_load_spec_missing_file(tmp_path):
    with pytest.raises(ValueError, match="no such file"):
        load_spec(tmp_path / "none.yml")


def test_nominal_errors_depend_on_c1_only(tmp_path):
    """The loop's scaling: undisturbed, HB's relative errors are the same at every mu*Omega."""
    s = run_sweep(parse_spec(SPEC), tmp_path)
    rows = json.loads((tmp_path / "results.json").read_text())["rows"]
    assert s["n_computed"] == 8 and len(rows) == 8
    nominal = [r for r in rows if not r["disturbed"]]
    for c1 in (1.5, 2.5):
        errs = [r["err_amplitude"] for r in nominal if r["c1"] == c1]
        assert errs[0] == pytest.approx(errs[1], rel=1e-4) and abs(errs[0]) < 0.05
    assert all(r["sim_steady"] for r in nominal)


def test_interrupted_sweep_resumes_with_exactly_the_missing_tasks(tmp_path):
    spec = parse_spec(SPEC)
    n, k = len(spec.tasks), 3
    first = run_sweep(spec, tmp_path, limit=k)
    assert (first["n_computed"], first["n_missing"]) == (k, n - k)
    assert len(json.loads((tmp_path / "results.json").read_text())["rows"]) == k  # the table so far
    second = run_sweep(spec, tmp_path)
    assert (second["n_done_before"], second["n_computed"], second["n_missing"]) == (k, n - k, 0)
    lines = (tmp_path / "results.jsonl").read_text().splitlines()
    assert len(lines) == n and len({json.loads(x)["key"] for x in lines}) == n  # nothing counted twice
    assert run_sweep(spec, tmp_path)["n_computed"] == 0


def test_driver_killed_mid_line_loses_only_that_task(tmp_path):
    spec = parse_spec(SPEC)
    run_sweep(spec, tmp_path, limit=4)
    log = tmp_path / "results.jsonl"
    data = log.read_bytes()
    log.write_bytes(data[:-40])  # the last record cut in the middle, as by a kill during write()
    assert len(read_log(log)) == 3
    again = run_sweep(spec, tmp_path)
    assert again["n_done_before"] == 3 and again["n_computed"] == len(spec.tasks) - 3
    assert all(json.loads(x) for x in log.read_text().splitlines())  # the torn line was cut, not kept
    assert len(read_log(log)) == len(spec.tasks)


def test_duplicate_lines_count_once(tmp_path):
    with ResultLog(tmp_path) as log:
        for v in (1.0, 2.0):
            log.append({"key": "a", "result": {"x": v}})
    assert read_log(tmp_path / "results.jsonl")["a"]["result"]["x"] == 1.0


def test_heatmap_needs_one_row_per_cell(tmp_path):
    pytest.importorskip("matplotlib")
    rows = [{"study": "s", "a": a, "b": b, "f": f, "v": (a + 1) * b / 10} for a in (1, 2) for b in (1, 2, 3)
            for f in (0, 1)]
    path = heatmap(rows, ["v"], "a", "b", tmp_path / "h.png", facet="f")
    assert path.stat().st_size > 1000
    with pytest.raises(ValueError, match="several rows"):
        heatmap(rows, "v", "a", "b", tmp_path / "h2.png")
    with pytest.raises(ValueError, match="no column"):
        heatmap(rows, "w", "a", "b", tmp_path / "h3.png", facet="f")


def _lines(path):
    return path.read_bytes().count(b"\n") if path.exists() else 0


def _start(spec_path, out):
    import os
    import subprocess
    import sys

    env = {**os.environ, "NUMBA_NUM_THREADS": "1"}
    return subprocess.Popen([sys.executable, "-m", "chatter_gym.cli", "sweep", str(spec_path), "--out", str(out),
                             "--n-jobs", "1", "--json"], env=env, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)


def _interrupt_after(proc, log, n_lines, sig, timeout=120):
    import time

    t0 = time.monotonic()
    while _lines(log) < n_lines and proc.poll() is None:
        assert time.monotonic() - t0 < timeout, "the sweep did not progress"
        time.sleep(0.05)
    proc.send_signal(sig)
    return proc.wait(timeout=60)


def test_ctrl_c_and_killed_driver_resume(tmp_path):
    """Ctrl-C in the driver after 2 tasks, then the real command killed with SIGKILL mid-run; a
    third run computes exactly what is still missing and every task is in the table once."""
    import signal

    import yaml

    from chatter_gym.sweep import sweep_task

    spec = {"name": "kill", "compute": ["simulate"], "studies": [{"name": "s", "fixed": {
        "mu": 0.01, "controller": "sta", "c2": 1.1, "disturbed": True, "mu_Omega": 0.001, "windows": 3},
        "grid": {"c1": [1.2, 1.4, 1.6, 1.8, 2.0, 2.2, 2.4, 2.6]}}]}
    path = tmp_path / "spec.yml"
    path.write_text(yaml.safe_dump(spec))
    out, n = tmp_path / "out", 8
    log = out / "results.jsonl"
    calls = []

    def ctrl_c_at_third(*args):
        calls.append(1)
        if len(calls) == 3:
            raise KeyboardInterrupt  # what Ctrl-C raises in the driver
        return sweep_task(*args)

    with pytest.raises(KeyboardInterrupt):
        run_sweep(load_spec(path), out, task_fn=ctrl_c_at_third)
    assert len(read_log(log)) == 2
    assert len(json.loads((out / "results.json").read_text())["rows"]) == 2  # the table was written on the way out
    _interrupt_after(_start(path, out), log, 3, signal.SIGKILL)
    k = len(read_log(log))
    assert 2 < k < n
    last = run_sweep(load_spec(path), out)
    assert (last["n_done_before"], last["n_computed"]) == (k, n - k)
    assert len(read_log(log)) == n == len(json.loads((out / "results.json").read_text())["rows"])


def test_oracle_points_fill_the_driver_s_cache(tmp_path):
    from baselines.oracle import search_oracle

    budget = {"grid": 2, "fosmc_grid": 2, "maxfev": 0, "fosmc_maxfev": 0, "finalists": 1}
    spec = parse_spec({"name": "o", "compute": ["hb", "oracle"], "studies": [{"name": "s", "fixed": {
        "controller": "sta", "max_episode_steps": 3, "oracle_budget": budget}, "grid": {"mu": [0.01, 0.1]}}]})
    run_sweep(spec, tmp_path / "out", oracle_cache=tmp_path / "cache")
    rows = json.loads((tmp_path / "out" / "results.json").read_text())["rows"]
    assert len(list((tmp_path / "cache").glob("oracle-*.json"))) == 2
    for r in rows:  # the same search as the evaluation's oracle, found in the cache the sweep wrote
        direct = search_oracle({"mu": r["mu"], "alpha": 1.0, "Omega": 1.0}, env_kwargs={"max_episode_steps": 3},
                               budget=__import__("baselines").OracleBudget(**budget), cache_dir=tmp_path / "cache")
        assert (r["oracle_reward"], r["oracle_controller"]) == (direct["reward"], direct["controller"])
    with pytest.raises(ValueError, match="oracle_budget"):
        parse_spec({**SPEC, "compute": ["oracle"], "defaults": {"oracle_budget": {"grid": 1}}})


def test_a_limited_run_draws_the_heatmaps_it_has_rows_for(tmp_path, capsys):
    """``sweep --limit``: the studies not reached yet have no rows; their heatmaps are skipped with a
    line on stderr (the run exits 0), the others are drawn."""
    pytest.importorskip("matplotlib")
    import yaml

    from chatter_gym.cli.main import main

    fixed = {"mu": 0.01, "controller": "sta", "c2": 1.1, "disturbed": False, "windows": 3}
    spec = {"name": "lim", "compute": ["simulate", "hb"],
            "studies": [{"name": "a", "fixed": fixed, "grid": {"c1": [1.5, 2.5], "mu_Omega": [0.05, 0.5]}},
                        {"name": "b", "fixed": fixed, "grid": {"c1": [1.5, 2.5], "mu_Omega": [0.05, 0.5]}}],
            "heatmaps": [{"study": "a", "columns": ["err_amplitude"], "x": "mu_Omega", "y": "c1", "file": "a.png"},
                         {"study": "b", "columns": ["err_amplitude"], "x": "mu_Omega", "y": "c1", "file": "b.png"}]}
    path = tmp_path / "spec.yml"
    path.write_text(yaml.safe_dump(spec))
    out = tmp_path / "out"
    assert main(["sweep", str(path), "--out", str(out), "--limit", "4", "--n-jobs", "1"]) == 0
    assert (out / "a.png").is_file() and not (out / "b.png").exists()
    assert "b.png): skipped, no rows yet" in capsys.readouterr().err
