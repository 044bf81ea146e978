"""The sweep spec's schema: every bad value is a SpecError naming its key path, the size is counted
before anything expands, names are one path component, files' faults name the file; and random
specs never raise anything else (hypothesis)."""

import copy
import json
import math
import tracemalloc

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from chatter_gym.sweep import (
    MAX_POINTS,
    PARAMETERS,
    SpecError,
    build_point,
    count_points,
    heatmaps_from_spec,
    load_spec,
    parse_spec,
)
from chatter_gym.sweep import spec as spec_mod
from chatter_gym.sweep.schema import INT_RANGES, PARAMETER_TYPES

BASE = {"name": "tiny", "compute": ["hb"],
        "studies": [{"name": "s", "fixed": {"mu": 0.01, "controller": "sta", "c2": 1.1},
                     "grid": {"c1": [1.5, 2.5], "mu_Omega": {"linspace": [0.05, 0.5, 2]}}}]}


def with_(path: str, value):
    """BASE with the value at ``path`` (dots and [i]) set (or deleted if value is ...)."""
    data = copy.deepcopy(BASE)
    keys = [int(k) if k.isdigit() else k for k in path.replace("[", ".").replace("]", "").split(".")]
    node = data
    for k in keys[:-1]:
        node = node[k]
    if value is ...:
        del node[keys[-1]]
    else:
        node[keys[-1]] = value
    return data


BAD = [  # (path, value, the error's key path, a word of its message)
    ("studies[0].fixed.disturbed", "no", "studies[0].fixed.disturbed", "true or false"),          # G9
    ("studies[0].fixed.disturbed", 1, "studies[0].fixed.disturbed", "true or false"),
    ("studies[0].fixed.mu", True, "studies[0].fixed.mu", "real number"),                       # G9: mu: true
    ("studies[0].fixed.mu", [1, 2], "studies[0].fixed.mu", "real number"),                     # G5
    ("studies[0].fixed.mu", {"a": 1}, "studies[0].fixed.mu", "real number"),                   # G5
    ("studies[0].fixed.mu", "0.01", "studies[0].fixed.mu", "real number"),
    ("studies[0].fixed.mu", math.nan, "studies[0].fixed.mu", "real number"),
    ("studies[0].fixed.windows", 10**9, "studies[0].fixed.windows", "[1, 1000]"),              # G5: memory bomb
    ("studies[0].fixed.windows", 2.0, "studies[0].fixed.windows", "integer"),
    ("studies[0].fixed.actuator_order", 10**6, "studies[0].fixed.actuator_order", "[0, 20]"),
    ("studies[0].fixed.dt_factor", 1e-9, "studies[0].fixed.dt_factor", "[0.001, 10]"),
    ("studies[0].fixed.plant_num", [1, "a"], "studies[0].fixed.plant_num[1]", "real number"),
    ("studies[0].fixed.plant_num", [], "studies[0].fixed.plant_num", "coefficients"),
    ("studies[0].fixed.oracle_budget", {"grid": 10**6}, "studies[0].fixed.oracle_budget.grid", "[2, 50]"),
    ("studies[0].fixed.controller", "pid", "studies[0].fixed.controller", "sta"),
    ("studies[0].fixed.colour", 1, "studies[0].fixed.colour", "unknown parameters"),
    ("studies[0].grid.c1", {"linspace": [1, 2, True]}, "studies[0].grid.c1.linspace[2]", "integer"),  # G9
    ("studies[0].grid.c1", {"linspace": ["a", 2, 3]}, "studies[0].grid.c1.linspace[0]", "real number"),  # G8
    ("studies[0].grid.c1", {"linspace": [1, 2, 0]}, "studies[0].grid.c1.linspace[2]", "n >= 1"),
    ("studies[0].grid.c1", {"logspace": [1, 400, 3]}, "studies[0].grid.c1.logspace[1]", "exponent"),
    ("studies[0].grid.c1", {"geomspace": [1, 2, 3]}, "studies[0].grid.c1", "linspace"),
    ("studies[0].grid.c1", [], "studies[0].grid.c1", "non-empty list"),
    ("studies[0].grid.c1", [1.5, False], "studies[0].grid.c1[1]", "real number"),
    ("studies[0].grid.disturbed", {"linspace": [0, 1, 2]}, "studies[0].grid.disturbed.linspace[0]", "true or false"),
    ("studies[0].grid.controller", [{"controller": "sta", "k1": "x"}], "studies[0].grid.controller[0].k1", "real"),
    ("studies[0].grid.controller", [{"k1": 1.0}], "studies[0].grid.controller[0]", "must set 'controller'"),
    ("studies[0].points", 3, "studies[0].points", "list of mappings"),                           # G5
    ("studies[0].points", [3], "studies[0].points[0]", "mapping"),
    ("studies[0].grid", [1], "studies[0].grid", "mapping"),
    ("studies[0].fixed", [1], "studies[0].fixed", "mapping"),
    ("studies[0].colour", 1, "studies[0]", "unknown keys"),
    ("compute", [], "compute", "non-empty list"),                                                 # G9
    ("compute", "hb", "compute", "non-empty list"),
    ("compute", ["hb", "hb"], "compute", "distinct"),
    ("defaults", {"mu": True}, "defaults.mu", "real number"),
    ("heatmaps", [3], "heatmaps[0]", "mapping"),                                                  # G5
    ("heatmaps", 3, "heatmaps", "list"),
    ("heatmaps", [{"columns": ["hb_amplitude"], "x": "c1"}], "heatmaps[0]", "missing ['y']"),
    ("heatmaps", [{"columns": 3, "x": "c1", "y": "mu_Omega"}], "heatmaps[0].columns", "column name"),
    ("heatmaps", [{"columns": "a", "x": "c1", "y": "mu_Omega", "log": "yes"}], "heatmaps[0].log", "true or false"),
    ("heatmaps", [{"columns": "a", "x": "c1", "y": "mu_Omega", "study": "nope"}], "heatmaps[0].study", "no study"),
    ("heatmaps", [{"columns": "a", "x": "c1", "y": "mu_Omega", "file": "../x.png"}], "heatmaps[0].file", "component"),
    ("description", 3, "description", "text"),
    ("max_points", 0, "max_points", ">= 1"),
    ("studies", [], "studies", "non-empty list"),
    ("studies", {"name": "s"}, "studies", "non-empty list"),
]


@pytest.mark.parametrize("path, value, where, word", BAD, ids=[f"{p}={v!r}"[:60] for p, v, _, _ in BAD])
def test_a_bad_value_is_a_spec_error_naming_its_key_path(path, value, where, word):
    with pytest.raises(SpecError) as e:
        parse_spec(with_(path, value), file="s.yml")
    assert e.value.where == where and word in e.value.detail, str(e.value)
    assert str(e.value).startswith(f"s.yml: {where}: ")
    assert isinstance(e.value, ValueError)  # the CLI's error: line and exit 2


def test_every_parameter_has_a_type():
    assert set(PARAMETER_TYPES) == set(PARAMETERS)
    for name, (lo, hi) in INT_RANGES.items():
        assert lo <= PARAMETERS[name] <= hi  # every default inside its own range


def test_the_api_refuses_a_text_boolean_too():
    # compute_point's path (G9: bool('no') was True, and ran the point disturbed)
    with pytest.raises(ValueError, match="disturbed: expected true or false, got 'no'"):
        build_point({"c1": 1.5, "disturbed": "no"})
    assert build_point({"c1": 1.5, "disturbed": False})["disturbance"] is None


def test_a_huge_spec_is_refused_from_its_count_without_expanding(monkeypatch):
    # G4: two axes of 10^5 values each. Counted from n, never allocated: the expansion is never
    # reached (it would raise here) and the memory the refusal takes is a few kB, not gigabytes.
    def expanded(*_):
        raise AssertionError("the spec was expanded")

    monkeypatch.setattr(spec_mod, "_study_points", expanded)
    data = {"studies": [{"grid": {"c1": {"linspace": [1, 2, 10**5]}, "c2": {"logspace": [0, 1, 10**5]}}},
                        {"points": [{"c1": 1.0}]}]}
    assert count_points(data) == 10**10 + 1
    tracemalloc.start()
    with pytest.raises(SpecError, match=r"expands to 10000000001 points \('study0': 10000000000, 'study1': 1\)"):
        parse_spec(data)
    peak = tracemalloc.get_traced_memory()[1]
    tracemalloc.stop()
    assert peak < 1_000_000


def test_max_points_is_a_deliberate_bound():
    data = with_("studies[0].grid.c1", [1.5, 2.0, 2.5])  # 3 x 2 = 6 points
    assert count_points(data) == 6 and MAX_POINTS >= 6
    with pytest.raises(SpecError, match="expands to 6 points .* more than max_points = 5; set max_points: 6"):
        parse_spec({**data, "max_points": 5})
    assert len(parse_spec({**data, "max_points": 6}).tasks) == 6


@pytest.mark.parametrize("name", ["../../escaped", "/abs/dir", "x/y", "a\\b", "..", ".", "", "  ", "c:x", "a\nb",
                                  3, ["x"]])
def test_names_are_one_path_component(name):
    # G15: the spec's name is the default output directory runs/sweep/<name>; a study's name makes a
    # heatmap's default file name
    with pytest.raises(SpecError) as e:
        parse_spec({**BASE, "name": name})
    assert e.value.where == "name"
    with pytest.raises(SpecError) as e:
        parse_spec(with_("studies[0].name", name))
    assert e.value.where == "studies[0].name"


def test_plain_names_pass():
    for name in ("hb-trust", "paper002-pfsm", "run_1.v2", "ünïcode"):
        assert parse_spec({**BASE, "name": name}).name == name


@pytest.mark.parametrize("content, suffix, words", [
    (b"name: [1,\nstudies: {", ".yml", "invalid YAML at line 2, column 11"),               # G5
    (b"name: x\n\tstudies: []\n", ".yml", "line 2, column 1: found character '\\t'"),       # G5: a tab
    (b'{"name": "x", "studies": [', ".json", "invalid JSON at line 1, column 27"),           # G5: truncated JSON
    (b'!!python/object/apply:os.system ["touch PWNED"]\n', ".yml", "no tags"),               # G5
    (b"name: x\nstudies: [{fixed: {mu: 0.01, mu: 0.1}}]\n", ".yml", "duplicate key 'mu'"),
    (b'{"name": "x", "name": "y"}', ".json", "duplicate keys ['name']"),
    (b"\xea\x80\x00\xff garbage", ".yml", "not UTF-8 text (byte 0xea at offset 0)"),        # G8
    (b"- 1\n- 2\n", ".yml", "a mapping (the spec)"),
])
def test_file_faults_name_the_file(tmp_path, content, suffix, words):
    path = tmp_path / f"spec{suffix}"
    path.write_bytes(content)
    with pytest.raises(SpecError) as e:
        load_spec(path)
    assert str(e.value).startswith(f"{path}: ") and words in str(e.value), str(e.value)
    assert not (tmp_path / "PWNED").exists()


def test_a_directory_or_missing_file_is_named(tmp_path):
    for p, words in ((tmp_path, "is a directory"), (tmp_path / "none.yml", "no such file")):
        with pytest.raises(SpecError, match=f"^{p}: {words}"):
            load_spec(p)


def test_a_limited_run_skips_heatmaps_without_rows(tmp_path, capsys):
    # `sweep docs/sweeps/hb_trust.yml --limit 2`: rows of the first study only; the second study's
    # heatmap is skipped with a line on stderr instead of failing the run
    rows = [{"study": "a", "x": 1.0, "y": 2.0, "v": 0.5}, {"study": "a", "x": 2.0, "y": 2.0, "v": 0.25}]
    entries = [{"study": "a", "columns": "v", "x": "x", "y": "y", "file": "a.png"},
               {"study": "b", "columns": "v", "x": "x", "y": "y", "file": "b.png"}]
    drawn = heatmaps_from_spec(rows, entries, tmp_path)
    assert [p.name for p in drawn] == ["a.png"] and (tmp_path / "a.png").stat().st_size > 0
    assert not (tmp_path / "b.png").exists()
    assert "heatmaps[1] (b.png): skipped, no rows yet" in capsys.readouterr().err


# ---------------------------------------------------------------------------- hypothesis
SCHEMA = settings(max_examples=60, deadline=None, derandomize=True, suppress_health_check=[HealthCheck.too_slow])
KEYS = sorted({*PARAMETERS, "name", "compute", "defaults", "studies", "heatmaps", "fixed", "grid", "points",
               "linspace", "logspace", "columns", "x", "y", "study", "file"})
SCALARS = st.one_of(st.none(), st.booleans(), st.integers(-10**12, 10**12), st.floats(), st.text(max_size=4),
                    st.sampled_from(["sta", "fosmc", "pfsm", "no", "integrator", "exact", "../x", "hb", "simulate"]))
VALUES = st.recursive(SCALARS, lambda inner: st.one_of(st.lists(inner, max_size=4),
                                                       st.dictionaries(st.sampled_from(KEYS), inner, max_size=4)),
                      max_leaves=10)
PARAMS = st.dictionaries(st.sampled_from(sorted(PARAMETERS)), VALUES, max_size=4)
AXIS = st.one_of(VALUES, st.fixed_dictionaries({"linspace": st.lists(SCALARS, min_size=3, max_size=3)}))
STUDY = st.fixed_dictionaries({}, optional={"name": SCALARS, "fixed": st.one_of(PARAMS, VALUES),
                                            "grid": st.dictionaries(st.sampled_from(sorted(PARAMETERS)), AXIS, max_size=3),
                                            "points": st.one_of(st.lists(PARAMS, max_size=3), VALUES)})
SPECS = st.one_of(VALUES, st.fixed_dictionaries({"studies": st.one_of(st.lists(STUDY, max_size=3), VALUES)},
                                                optional={"name": SCALARS, "compute": VALUES, "defaults": PARAMS,
                                                          "heatmaps": VALUES}))


@SCHEMA
@given(data=SPECS)
def test_random_specs_raise_only_spec_errors(monkeypatch_module, data):
    try:
        spec = parse_spec(data)
    except SpecError:
        return
    assert len(spec.tasks) == count_points(data)


POS = st.floats(1e-2, 1e2)
VALID_STUDY = st.fixed_dictionaries(
    {"fixed": st.fixed_dictionaries({"mu": POS}, optional={"controller": st.sampled_from(["sta", "fosmc"]),
                                                            "disturbed": st.booleans(), "alpha": POS}),
     "grid": st.dictionaries(st.sampled_from(["c1", "c2", "m", "mu_Omega", "actuator_order", "disturbed"]),
                             st.just(None), min_size=1, max_size=3)})


@st.composite
def valid_specs(draw):
    studies = []
    for i, s in enumerate(draw(st.lists(VALID_STUDY, min_size=1, max_size=2))):
        grid = {}
        for axis in s["grid"]:
            if axis == "actuator_order":
                grid[axis] = draw(st.lists(st.integers(0, 3), min_size=1, max_size=3, unique=True))
            elif axis == "disturbed":
                grid[axis] = draw(st.lists(st.booleans(), min_size=1, max_size=2, unique=True))
            elif draw(st.booleans()):
                grid[axis] = {"linspace": [draw(POS), draw(POS), draw(st.integers(1, 3))]}
            else:
                grid[axis] = draw(st.lists(POS, min_size=1, max_size=3, unique=True))
        points = draw(st.lists(st.fixed_dictionaries({"c1": POS}), max_size=2))
        studies.append({"name": f"s{i}", "fixed": s["fixed"], "grid": grid, "points": points})
    return {"name": "v", "compute": draw(st.sampled_from([["hb"], ["simulate", "hb"]])), "studies": studies}


@SCHEMA
@given(data=valid_specs())
def test_valid_specs_expand_to_their_count(data):
    try:
        spec = parse_spec(json.loads(json.dumps(data)))
    except SpecError as e:
        # the one refusal of a well-typed spec: a repeated point (a linspace or an extra point that meets
        # another; 13 % of 300 examples, all of this kind); never a type or range error of a value
        # the strategy typed
        assert e.detail.startswith("the same point as point "), str(e)
        assert e.where.startswith("studies[") and " point " in e.where, str(e)
        return
    assert len(spec.tasks) == count_points(data)
    for t in spec.tasks:
        assert isinstance(t.params.get("disturbed", False), bool)


@pytest.fixture(scope="module")
def monkeypatch_module():
    # a small point limit for the random specs (a random linspace of n = 90000 would otherwise be
    # expanded and every point built: accepted, but slow)
    mp = pytest.MonkeyPatch()
    mp.setattr(spec_mod, "MAX_POINTS", 200)
    yield mp
    mp.undo()
