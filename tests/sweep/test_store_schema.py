"""A well-formed but wrong line of a sweep's results.jsonl is named (file and line), its task is
computed again, the log is rewritten without it and the table is the clean run's; a directory in
place of the log or the table is an error naming it before any task runs."""

import json
import shutil
import warnings

import pytest

from chatter_gym.sweep import parse_spec, read_log, run_sweep
from chatter_gym.sweep.store import LOG_SCHEMA, ResultLog

SPEC = parse_spec({"name": "store", "compute": ["hb"], "studies": [{"name": "s", "fixed": {
    "mu": 0.01, "controller": "sta", "c2": 1.1}, "grid": {"c1": [1.5, 2.0, 2.5]}}]})


def fake_task(params, compute, oracle_request=None):
    """A task with a closed-form result (the store is under test, not the physics)."""
    return {"result": {"x": params["c1"] * params["c2"], "tags": [params["c1"]]}, "seconds": 0.0}


def _run(out, **kw):
    calls = []

    def task(*args):
        calls.append(args[0]["c1"])
        return fake_task(*args)

    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        summary = run_sweep(SPEC, out, task_fn=task, **kw)
    return summary, calls, [w for w in caught if issubclass(w.category, RuntimeWarning)]


@pytest.fixture(scope="module")
def clean(tmp_path_factory):
    out = tmp_path_factory.mktemp("clean") / "out"
    summary, calls, caught = _run(out)
    assert summary["n_computed"] == 3 and caught == []
    return out


def _line(**changes):
    def apply(text):
        rec = json.loads(text)
        rec.update(changes)
        return json.dumps({k: v for k, v in rec.items() if v is not ...})
    return apply


#: name -> (line 2's text -> its replacement)
CORRUPTIONS = {
    "missing result": _line(result=...),
    "missing key": _line(key=...),
    "result a number": _line(result=5),
    "result a list": _line(result=[1, 2]),
    "key a list": _line(key=[1]),
    "index a bool": _line(index=True),
    "seconds NaN": lambda t: t.replace('"seconds": 0.0', '"seconds": NaN'),
    "params a list": _line(params=[1]),
    "a list of the record": lambda t: f"[{t}]",
    "truncated": lambda t: t[: len(t) // 2],
    "NUL bytes": lambda t: "\0" * 16,
    "blank": lambda t: "",
}


@pytest.mark.parametrize("how", list(CORRUPTIONS))
def test_a_bad_line_is_named_recomputed_and_dropped(clean, tmp_path, how):
    out = tmp_path / "out"
    shutil.copytree(clean, out)
    log = out / "results.jsonl"
    lines = log.read_text().splitlines()
    lost = json.loads(lines[1])["params"]["c1"]
    lines[1] = CORRUPTIONS[how](lines[1])
    log.write_text("\n".join(lines) + "\n")
    summary, calls, caught = _run(out)
    (w,) = caught
    assert str(w.message).startswith(f"sweep log: ignoring the corrupt entry {log}, line 2 (")
    assert calls == [lost] and summary["n_computed"] == 1  # that task, and only it, computed again
    good = log.read_text().splitlines()
    assert len(good) == 3 and all(LOG_SCHEMA.problem(json.loads(x)) is None for x in good)  # rewritten good
    assert (out / "results.json").read_text() == (clean / "results.json").read_text()
    assert (out / "results.csv").read_text() == (clean / "results.csv").read_text()
    assert _run(out)[1:] == ([], [])  # the next run: nothing to say, nothing to do


def test_a_torn_last_line_is_named_cut_and_recomputed(clean, tmp_path):
    out = tmp_path / "out"
    shutil.copytree(clean, out)
    log = out / "results.jsonl"
    log.write_bytes(log.read_bytes()[:-20])
    summary, calls, caught = _run(out)
    assert len(caught) == 1 and f"{log}, line 3" in str(caught[0].message) and calls == [2.5]
    assert (out / "results.json").read_text() == (clean / "results.json").read_text()


def test_a_line_of_another_spec_is_kept_and_does_not_count(clean, tmp_path):
    """A well-formed line whose key is no task of this spec (another spec in the same directory):
    not an error; the task it replaced is computed again."""
    out = tmp_path / "out"
    shutil.copytree(clean, out)
    log = out / "results.jsonl"
    lines = log.read_text().splitlines()
    lines[0] = _line(key="0" * 16)(lines[0])
    log.write_text("\n".join(lines) + "\n")
    summary, calls, caught = _run(out)
    assert caught == [] and calls == [1.5]
    assert (out / "results.json").read_text() == (clean / "results.json").read_text()


@pytest.mark.parametrize("name", ["results.jsonl", "results.csv", "results.json"])
def test_a_directory_in_place_of_a_store_file_is_an_error_naming_it(clean, tmp_path, name):
    out = tmp_path / "out"
    shutil.copytree(clean, out)
    (out / name).unlink()
    (out / name).mkdir()
    with pytest.raises(ValueError, match=f"{out / name} is a directory, not a file"):
        ResultLog(out)
    with pytest.raises(ValueError, match="is a directory"):
        _run(out)


def test_an_output_path_under_a_file_is_an_error_naming_it(tmp_path):
    (tmp_path / "afile").write_text("")
    for out in (tmp_path / "afile", tmp_path / "afile" / "sub"):
        with pytest.raises(ValueError, match=f"sweep output directory {out}: cannot create it"):
            ResultLog(out)


def test_read_log_of_a_directory_is_one_warning_and_empty(tmp_path):
    with pytest.warns(RuntimeWarning, match="is a directory") as caught:
        assert read_log(tmp_path) == {}
    assert len(caught) == 1
