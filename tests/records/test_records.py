"""The validating reader of the project's stores (chatter_gym.records): strict fields, one warning
per bad entry naming the file (and line), never an exception for a file's content."""

import json
import math
import os
import warnings

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from chatter_gym.records import (Field, RecordError, Schema, check_file_path, read_json_record,
                                 read_record, scan_jsonl, warn_bad_entry)

SCHEMA = Schema("test store", {
    "key": Field(str), "n": Field(int), "x": Field(float), "flag": Field(bool), "tags": Field(list, items=Field(str)),
    "pair": Field(list, items=Field(float), length=2), "sub": Field(dict, fields=Schema("sub", {"a": Field(int)})),
    "kind": Field(str, choices=("p", "q")), "maybe": Field(float, nullable=True), "extra": Field(int, required=False),
}, check=lambda r: None if r["n"] >= len(r["tags"]) else "n must be >= the number of tags")

GOOD = {"key": "k", "n": 2, "x": 0.5, "flag": False, "tags": ["a"], "pair": [1.0, 2], "sub": {"a": 1}, "kind": "p",
        "maybe": None}


def _caught(fn, *args, **kwargs):
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        out = fn(*args, **kwargs)
    return out, [w for w in caught if issubclass(w.category, RuntimeWarning)]


def test_a_good_record_has_no_problem_and_unknown_fields_are_allowed():
    assert SCHEMA.problem(GOOD) is None
    assert SCHEMA.problem({**GOOD, "newer_field": [1, 2], "extra": 3}) is None
    assert SCHEMA.validate(GOOD) is GOOD


#: (field, bad value, what the reason must say)
BAD_VALUES = [
    ("n", True, "'n' must be an integer, got True"),  # a bool is not an int
    ("n", 2.0, "'n' must be an integer"),
    ("n", "2", "'n' must be an integer"),
    ("x", float("nan"), "'x' must be a finite number, got nan"),
    ("x", float("inf"), "'x' must be a finite number"),
    ("x", False, "'x' must be a finite number"),
    ("x", None, "'x' must be a finite number, got None"),
    ("flag", 0, "'flag' must be a boolean"),
    ("tags", {"a": 1}, "'tags' must be a list"),
    ("tags", ["a", 3], "'tags[1]' must be a string, got 3"),
    ("pair", [1.0], "'pair' must have 2 elements, got 1"),
    ("pair", [1.0, float("-inf")], "'pair[1]' must be a finite number"),
    ("sub", [1], "'sub' must be an object"),
    ("sub", {"a": "1"}, "'sub.a' must be an integer"),
    ("sub", {}, "'sub.a' is missing"),
    ("kind", "r", "'kind' must be one of ['p', 'q'], got 'r'"),
    ("maybe", "abc", "'maybe' must be a finite number or null"),
    ("extra", True, "'extra' must be an integer"),  # optional, but checked when present
]


@pytest.mark.parametrize(("name", "value", "reason"), BAD_VALUES, ids=[f"{n}={v!r}" for n, v, _ in BAD_VALUES])
def test_a_bad_field_is_named_with_the_reason(name, value, reason):
    record = {**GOOD, name: value}
    assert reason in SCHEMA.problem(record)
    with pytest.raises(RecordError, match="test store: bad record") as e:
        SCHEMA.validate(record)
    assert isinstance(e.value, ValueError)


def test_missing_fields_non_objects_and_the_cross_check():
    assert SCHEMA.problem({k: v for k, v in GOOD.items() if k != "kind"}) == "field 'kind' is missing"
    assert SCHEMA.problem({k: v for k, v in GOOD.items() if k != "extra"}) is None  # optional
    assert SCHEMA.problem([GOOD]) == "expected a JSON object, got list"
    assert SCHEMA.problem({**GOOD, "n": 0}) == "n must be >= the number of tags"


def test_finite_false_allows_non_finite_numbers_and_kinds_are_checked():
    f = Field(float, finite=False)
    assert f.problem(float("nan"), "'v'") is None and f.problem(math.inf, "'v'") is None
    assert "must be a number" in f.problem("1", "'v'")
    with pytest.raises(ValueError, match="Field kind"):
        Field(tuple)
    with pytest.raises(ValueError, match="Schema fields"):
        Schema("s", {"a": int})


def _bad_json_files(tmp_path):
    def link(p):
        os.symlink(tmp_path / "nowhere", p)

    return {
        "not JSON": lambda p: p.write_text('{"key": '),
        "empty": lambda p: p.write_text(""),
        "NUL bytes": lambda p: p.write_bytes(b"\0" * 32),
        "not UTF-8": lambda p: p.write_bytes(bytes(range(128, 256))),
        "a list": lambda p: p.write_text(json.dumps([GOOD])),
        "wrong key": lambda p: p.write_text(json.dumps({**GOOD, "key": "other"})),
        "NaN token": lambda p: p.write_text(json.dumps({**GOOD, "x": float("nan")})),
        "a directory": lambda p: p.mkdir(),
        "a broken symlink": link,
    }


@pytest.mark.parametrize("how", sorted(_bad_json_files(None)))
def test_a_bad_json_entry_is_one_warning_naming_the_file_and_none(tmp_path, how):
    path = tmp_path / "entry.json"
    _bad_json_files(tmp_path)[how](path)
    out, caught = _caught(read_json_record, path, SCHEMA, key="k")
    assert out is None and len(caught) == 1
    message = str(caught[0].message)
    assert message.startswith(f"test store: ignoring the corrupt entry {path} (") and message.endswith("recomputing it")
    assert caught[0].filename == __file__  # the warning points at the reader's caller


def test_a_good_entry_is_returned_and_an_absent_one_is_a_silent_miss(tmp_path):
    path = tmp_path / "entry.json"
    assert _caught(read_json_record, path, SCHEMA, key="k") == (None, [])
    path.write_text(json.dumps(GOOD))
    assert _caught(read_json_record, path, SCHEMA, key="k") == (GOOD, [])


def test_any_loader_error_is_a_bad_entry_shown_by_its_class(tmp_path):
    """A loader of another format (a checkpoint's zip, YAML) raising anything is one warning."""
    import zipfile

    path = tmp_path / "ckpt.zip"
    with zipfile.ZipFile(path, "w") as z:
        z.writestr("policy.pth", b"garbage inside a valid zip")

    def load(data):
        raise RuntimeError("invalid load key, 'g'")

    out, caught = _caught(read_record, path, load, store="checkpoint", remedy="skipping it")
    assert out is None and len(caught) == 1
    assert str(caught[0].message) == (f"checkpoint: ignoring the corrupt entry {path} "
                                      "(RuntimeError: invalid load key, 'g'); skipping it")
    assert _caught(read_record, path, lambda data: len(data))[0] == path.stat().st_size


def test_warn_bad_entry_names_the_line():
    with pytest.warns(RuntimeWarning, match=r"^s: ignoring the corrupt entry f\.jsonl, line 3 \(why\); redo$"):
        warn_bad_entry("s", "f.jsonl", "why", line=3, remedy="redo")


LOG = Schema("log", {"key": Field(str), "v": Field(int)})


def test_a_jsonl_log_skips_each_bad_line_with_its_number(tmp_path):
    path = tmp_path / "log.jsonl"
    lines = [b'{"key": "a", "v": 1}', b'{"key": "b", "v": true}', b"", b"\0\0", b'{"key": "c", "v": 3}',
             b'["a"]', b'{"key": "d", "v": 4, "s": "x\\ry"}', b'{"key": "e",\r "v": 5}']
    path.write_bytes(b"\n".join(lines) + b'\n{"key": "f", "v"')  # and a torn last line
    scan, caught = _caught(scan_jsonl, path, LOG)
    assert [r["key"] for r in scan.records] == ["a", "c", "d", "e"]  # a raw \r stays inside its line
    assert scan.lines == [lines[i] + b"\n" for i in (0, 4, 6, 7)]
    assert (scan.n_bad, scan.torn, scan.clean) == (4, True, False)
    assert [str(w.message).split(" (")[0].rsplit(" ", 1)[1] for w in caught] == ["2", "3", "4", "6", "9"]
    assert all(f"{path}, line" in str(w.message) for w in caught)
    assert "'v' must be an integer, got True" in str(caught[0].message)
    assert "cut short" in str(caught[-1].message)


def test_a_clean_log_is_clean_and_a_missing_or_directory_log_is_empty(tmp_path):
    path = tmp_path / "log.jsonl"
    scan, caught = _caught(scan_jsonl, path, LOG)
    assert (scan.records, scan.clean, caught) == ([], True, [])
    path.write_text('{"key": "a", "v": 1}\n{"key": "b", "v": 2}\n')
    scan, caught = _caught(scan_jsonl, path, LOG)
    assert scan.clean and len(scan.records) == 2 and caught == []
    path.unlink()
    path.mkdir()
    scan, caught = _caught(scan_jsonl, path, LOG)
    assert scan.records == [] and len(caught) == 1 and "is a directory" in str(caught[0].message)


def test_check_file_path_refuses_a_directory_and_accepts_a_file_or_nothing(tmp_path):
    assert check_file_path(tmp_path / "new.csv", "the table") == tmp_path / "new.csv"
    (tmp_path / "f.csv").write_text("")
    assert check_file_path(tmp_path / "f.csv", "the table") == tmp_path / "f.csv"
    (tmp_path / "d.csv").mkdir()
    with pytest.raises(ValueError, match=r"the table .*d\.csv is a directory, not a file"):
        check_file_path(tmp_path / "d.csv", "the table")


JSON_VALUES = st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=5),
                           lambda inner: st.lists(inner, max_size=3) | st.dictionaries(st.text(max_size=3), inner,
                                                                                       max_size=3), max_leaves=8)


@settings(max_examples=150, deadline=None)
@given(name=st.sampled_from(sorted(GOOD) + ["extra"]), value=JSON_VALUES)
def test_any_json_value_in_any_field_is_a_record_or_one_warning(tmp_path_factory, name, value):
    """Never an exception from the content: a good record, or None and exactly one warning."""
    path = tmp_path_factory.mktemp("h") / "entry.json"
    record = {**GOOD, name: value}
    path.write_text(json.dumps(record))
    out, caught = _caught(read_json_record, path, SCHEMA, key="k")
    assert (out is None) == (len(caught) == 1) and len(caught) <= 1
    assert (out is None) == (SCHEMA.problem(json.loads(path.read_text())) is not None or name == "key" and value != "k")
