"""An oracle-cache entry that is well-formed JSON with the right key but missing or wrong-typed
fields is named in one warning, recomputed and replaced, and the result is the clean run's (not a
KeyError or a float() error on every later run)."""

import json
import math
import warnings

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from baselines import OracleBudget, search_oracle
from baselines.oracle_cache import ORACLE_SCHEMA, read_cached_oracle, write_cached_oracle

CHEAP = OracleBudget(grid=3, fosmc_grid=3, maxfev=4, fosmc_maxfev=2, finalists=1)
COND = {"mu": 0.01, "alpha": 1.0, "Omega": 10.0}
SHORT = {"max_episode_steps": 3}


def _edit(**changes):
    """A corruption: the good entry with ``changes`` (a value of ``...`` drops the field)."""
    def apply(entry):
        out = {**entry, **changes}
        return {k: v for k, v in out.items() if v is not ...}
    return apply


def _other_family(entry):
    return {**entry, "controller": "fosmc" if entry["controller"] == "sta" else "sta"}


#: name -> (the entry -> its corrupt replacement, written as JSON); each keeps the right key unless named so
CORRUPTIONS = {
    "only the key": lambda e: {"key": e["key"]},
    "missing controller": _edit(controller=...),
    "payload kept, results dropped": lambda e: {k: e[k] for k in ("key", "version", "physics", "condition",
                                                                 "env_kwargs", "seed", "n_episodes", "budget")},
    "every field abc": lambda e: {k: (v if k == "key" else "abc") for k, v in e.items()},
    "reward a string": _edit(reward="abc"),
    "seed a bool": _edit(seed=True),
    "reward NaN": _edit(reward=math.nan),
    "an action NaN": lambda e: {**e, "action": [math.nan] * len(e["action"])},
    "action a dict": _edit(action={"c1": 1.0}),
    "baseline_rewards a list": _edit(baseline_rewards=[1.0, 2.0]),
    "budget a list": _edit(budget=[3, 3, 4, 2, 1]),
    "budget grid a float": lambda e: {**e, "budget": {**e["budget"], "grid": 3.5}},
    "unknown controller": _edit(controller="pid"),
    "the other family": _other_family,
    "wrong key": _edit(key="0" * 20),
    "key a list": lambda e: {**e, "key": [e["key"]]},
    "a list of the entry": lambda e: [e],
}


@pytest.fixture(scope="module")
def cached(tmp_path_factory):
    cache = tmp_path_factory.mktemp("oracle")
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the clean run says nothing
        first = search_oracle(COND, env_kwargs=SHORT, budget=CHEAP, cache_dir=cache)
    (path,) = cache.glob("oracle-*.json")
    return cache, path, first


def _same(a, b):
    return {k: v for k, v in a.items() if k != "seconds"} == {k: v for k, v in b.items() if k != "seconds"}


@pytest.mark.parametrize("how", list(CORRUPTIONS))
def test_a_wrong_entry_is_named_recomputed_and_replaced(cached, how):
    cache, path, first = cached
    path.write_text(json.dumps(CORRUPTIONS[how](json.loads(path.read_text()))))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        again = search_oracle(COND, env_kwargs=SHORT, budget=CHEAP, cache_dir=cache)
    (w,) = [w for w in caught if issubclass(w.category, RuntimeWarning)]
    assert f"oracle cache: ignoring the corrupt entry {path} (" in str(w.message)
    assert _same(again, first)  # recomputed: the clean run's result
    replaced = json.loads(path.read_text())
    assert ORACLE_SCHEMA.problem(replaced) is None and _same(replaced, first)  # rewritten good
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        assert _same(read_cached_oracle(first["key"], cache), first)  # and read back without a word


def test_evaluate_survives_the_report_s_key_only_entry(cached):
    """G10's command in-process: the oracle of evaluate_policies on a {"key": K} entry."""
    from baselines import evaluate_policies, make_baselines

    cache, path, first = cached
    path.write_text(json.dumps({"key": first["key"]}))
    pols = {"oracle": make_baselines(SHORT, cache_dir=cache, budget=CHEAP)["oracle"]}
    with pytest.warns(RuntimeWarning, match="field 'version' is missing"):
        (rec,) = evaluate_policies(pols, [COND], env_kwargs=SHORT, n_episodes=1, seed=0)
    assert rec["reward"] == pytest.approx(first["reward"]) and _same(json.loads(path.read_text()), first)


def test_the_writer_refuses_what_the_reader_would_refuse(cached, tmp_path):
    cache, path, first = cached
    for bad in ({**first, "reward": math.nan}, {**first, "controller": "pid"}, {"key": first["key"]}):
        with pytest.raises(ValueError, match="oracle cache: bad entry to write"):
            write_cached_oracle(bad, tmp_path)
    assert list(tmp_path.iterdir()) == []


@settings(max_examples=60, deadline=None)
@given(name=st.sampled_from(sorted(ORACLE_SCHEMA.fields)),
       value=st.recursive(st.none() | st.booleans() | st.integers() | st.floats() | st.text(max_size=4),
                          lambda v: st.lists(v, max_size=3) | st.dictionaries(st.text(max_size=3), v, max_size=3),
                          max_leaves=6))
def test_any_json_value_in_any_field_is_a_hit_or_one_warning(cached, tmp_path_factory, name, value):
    """Reading never raises: the entry is returned (a value the schema accepts) or None with one warning."""
    _, path, first = cached
    cache = tmp_path_factory.mktemp("prop")
    entry = {**first, name: value}
    (cache / path.name).write_text(json.dumps(entry))
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        got = read_cached_oracle(first["key"], cache)
    assert len(caught) == (got is None)
    assert (got is None) == (ORACLE_SCHEMA.problem(json.loads(json.dumps(entry))) is not None
                             or name == "key" and value != first["key"])
