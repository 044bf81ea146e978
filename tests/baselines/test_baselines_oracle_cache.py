"""A corrupt oracle-cache entry is reported by path, ignored and recomputed (then replaced), so one
bad file never breaks every later evaluation."""

import json

import pytest

from baselines import OracleBudget, search_oracle

CHEAP = OracleBudget(grid=3, fosmc_grid=3, maxfev=4, fosmc_maxfev=2, finalists=1)
COND = {"mu": 0.01, "alpha": 1.0, "Omega": 10.0}
SHORT = {"max_episode_steps": 3}

CORRUPTIONS = {
    "truncated": lambda p: p.write_text(p.read_text()[:200]),
    "empty": lambda p: p.write_text(""),
    "nul_filled": lambda p: p.write_bytes(b"\0" * 64),
    "random_bytes": lambda p: p.write_bytes(bytes(range(128, 256))),
    "json_list": lambda p: p.write_text("[]"),
}


@pytest.fixture(scope="module")
def cached(tmp_path_factory):
    cache = tmp_path_factory.mktemp("oracle")
    first = search_oracle(COND, env_kwargs=SHORT, budget=CHEAP, cache_dir=cache)
    (path,) = cache.glob("oracle-*.json")
    return cache, path, first


@pytest.mark.parametrize("how", sorted(CORRUPTIONS))
def test_a_corrupt_entry_is_named_ignored_and_recomputed(cached, how):
    cache, path, first = cached
    CORRUPTIONS[how](path)
    with pytest.warns(RuntimeWarning, match=str(path.name)) as rec:
        again = search_oracle(COND, env_kwargs=SHORT, budget=CHEAP, cache_dir=cache)
    assert str(path) in str(rec[0].message)
    assert {k: v for k, v in again.items() if k != "seconds"} == {k: v for k, v in first.items() if k != "seconds"}
    assert json.loads(path.read_text())["key"] == first["key"]  # replaced by a valid entry
    assert not list(cache.glob("*.tmp"))


def test_a_directory_in_place_of_an_entry_is_reported_not_fatal(cached):
    cache, path, first = cached
    path.unlink()
    path.mkdir()
    try:
        with pytest.warns(RuntimeWarning, match="oracle cache"):
            again = search_oracle(COND, env_kwargs=SHORT, budget=CHEAP, cache_dir=cache)
        assert again["action"] == first["action"]
    finally:
        path.rmdir()


def test_evaluate_survives_a_corrupt_entry(cached):
    from baselines import evaluate_policies, make_baselines

    cache, path, first = cached
    path.write_text('{"key": ')  # the report's truncated file
    pols = {"oracle": make_baselines(SHORT, cache_dir=cache, budget=CHEAP)["oracle"]}
    with pytest.warns(RuntimeWarning, match="corrupt entry"):
        (rec,) = evaluate_policies(pols, [COND], env_kwargs=SHORT, n_episodes=1, seed=0)
    assert rec["reward"] == pytest.approx(first["reward"]) and json.loads(path.read_text())["key"] == first["key"]
