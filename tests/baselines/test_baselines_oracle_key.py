"""The oracle's cache key hashes its import closure: a change to any module the search runs is a miss."""

import shutil

import pytest

import baselines.oracle as oracle
from baselines.oracle import (ORACLE_MODULE, PROJECT_PACKAGES, installed_modules, oracle_request, physics_closure,
                              physics_fingerprint)
from baselines.oracle_cache import read_cached_oracle, write_cached_oracle
from chatter_gym.numba_cache import project_modules

CONDITION = {"mu": 0.05, "Omega": 1.0}


@pytest.fixture(scope="module")
def closure():
    return physics_closure()


@pytest.fixture
def tree(tmp_path):
    """A copy of the installed packages' sources: (modules of the copy, its root)."""
    for pkg in PROJECT_PACKAGES:
        src = installed_modules([pkg])[pkg].parent
        shutil.copytree(src, tmp_path / pkg, ignore=shutil.ignore_patterns("__pycache__"))
    return project_modules(tmp_path, PROJECT_PACKAGES), tmp_path


def _touch(path):
    with open(path, "a") as fh:
        fh.write("\n# changed\n")


def test_the_closure_is_found_from_the_installed_files(closure):
    import baselines
    import chatter_gym

    assert closure[ORACLE_MODULE].samefile(oracle.__file__)
    assert closure["chatter_gym"].samefile(chatter_gym.__file__) and closure["baselines"].samefile(baselines.__file__)
    # the designs set every reset's warm-up gains and the residual's base; parent packages run on import
    for name in ("chatter_gym.designs", "chatter_gym.params", "chatter_gym.envs.vector", "baselines.rollout",
                 "chatter_gym", "baselines"):
        assert name in closure
    assert not any(m.startswith("agents") for m in closure)  # the oracle imports no training code


def test_the_fingerprint_is_of_the_contents_not_the_location(tree):
    modules, _ = tree
    assert physics_fingerprint(modules) == physics_fingerprint(installed_modules()) == physics_fingerprint()


@pytest.mark.parametrize("module", ["chatter_gym.designs", "chatter_gym.params", "chatter_gym.envs.conditions",
                                    "chatter_gym.sim._kernel.careful", "baselines.rollout", "baselines.oracle"])
def test_a_change_in_the_closure_changes_the_fingerprint(tree, closure, module):
    modules, _ = tree
    assert module in closure
    before = physics_fingerprint(modules)
    _touch(modules[module])
    assert physics_fingerprint(modules) != before


def test_a_change_outside_the_closure_leaves_it(tree, closure):
    modules, _ = tree
    outside = [m for m in modules if m not in closure]
    assert "agents.training" in outside
    before = physics_fingerprint(modules)
    for m in outside:
        _touch(modules[m])
    assert physics_fingerprint(modules) == before


def test_a_new_import_brings_its_module_into_the_closure(tree, closure):
    modules, root = tree
    new = root / "chatter_gym" / "new_physics.py"
    new.write_text("GAIN = 1.0\n")
    modules = project_modules(root, PROJECT_PACKAGES)
    before = physics_fingerprint(modules)
    assert "chatter_gym.new_physics" not in physics_closure(modules)
    with open(modules["chatter_gym.designs"], "a") as fh:
        fh.write("\nfrom .new_physics import GAIN  # noqa\n")
    assert "chatter_gym.new_physics" in physics_closure(modules)
    after = physics_fingerprint(modules)
    new.write_text("GAIN = 2.0\n")
    assert len({before, after, physics_fingerprint(modules)}) == 3


def test_a_name_of_a_lazy_package_counts_as_its_module(tree):
    modules, root = tree
    pkg = root / "chatter_gym" / "lazy_physics"
    pkg.mkdir()
    (pkg / "__init__.py").write_text(
        "from importlib import import_module\n"
        "_LAZY = {'GAIN': 'impl', **{n: '.other' for n in ('A', 'B')}, **dict.fromkeys(('C',), 'chatter_gym.params')}\n"
        "def __getattr__(name):\n"
        "    return getattr(import_module('.' + _LAZY[name].lstrip('.'), __name__), name)\n")
    (pkg / "impl.py").write_text("GAIN = 1.0\n")
    (pkg / "other.py").write_text("A = B = 2.0\n")
    with open(root / "chatter_gym" / "designs.py", "a") as fh:
        fh.write("\nfrom .lazy_physics import GAIN  # noqa\n")
    modules = project_modules(root, PROJECT_PACKAGES)
    closure = physics_closure(modules)
    assert "chatter_gym.lazy_physics.impl" in closure and "chatter_gym.lazy_physics.other" not in closure
    before = physics_fingerprint(modules)
    (pkg / "impl.py").write_text("GAIN = 2.0\n")
    assert physics_fingerprint(modules) != before


def test_every_module_a_search_loads_is_in_the_closure(tmp_path):
    """Run a small search in a fresh interpreter: each project module it has imported is hashed."""
    import subprocess
    import sys

    script = (
        "import sys\n"
        "from baselines.oracle import OracleBudget, compute_oracle, oracle_request, physics_closure\n"
        "b = OracleBudget(grid=2, fosmc_grid=2, maxfev=0, fosmc_maxfev=0, finalists=1)\n"
        "compute_oracle(*oracle_request({'mu': 0.01, 'Omega': 10.0}, budget=b))\n"
        "loaded = {m for m in sys.modules if m.split('.')[0] in ('chatter_gym', 'baselines', 'agents')}\n"
        "print(sorted(loaded - set(physics_closure())))\n")
    out = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, check=True)
    assert out.stdout.strip() == "[]"


def test_a_changed_design_coefficient_is_a_cache_miss(tree, tmp_path, monkeypatch):
    modules, _ = tree
    monkeypatch.setattr(oracle, "physics_fingerprint", lambda: physics_fingerprint(modules))
    key, payload = oracle_request(CONDITION)
    cache = tmp_path / "cache"
    result = {"controller": "sta", "action": [0.0, 0.0], "reward": -1.0, "c1": 1.5, "c2": 1.1, "m": None,
              "baseline_rewards": {}, "n_evaluations": 1, "seconds": 0.0}  # a complete entry (ORACLE_SCHEMA)
    write_cached_oracle({"key": key, **payload, **result}, cache)
    assert read_cached_oracle(oracle_request(CONDITION)[0], cache)["reward"] == -1.0  # a hit
    designs = modules["chatter_gym.designs"]
    designs.write_text(designs.read_text() + "\nEXTRA_COEFFICIENT = 1.0001\n")
    new_key, new_payload = oracle_request(CONDITION)
    assert new_key != key and new_payload["physics"] != payload["physics"]
    assert read_cached_oracle(new_key, cache) is None  # a miss: the search runs again


def test_an_unknown_module_is_a_value_error():
    with pytest.raises(ValueError, match="not among"):
        physics_closure({}, "baselines.oracle")


class _Serial:
    def imap_unordered(self, fn, arg_list):
        for i, a in enumerate(arg_list):
            yield i, fn(*a)


def test_prefetch_says_what_it_searches(tmp_path, monkeypatch, capsys):
    result = {"controller": "sta", "action": [0.0, 0.0], "reward": 0.0, "c1": 1.5, "c2": 1.1, "m": None,
              "baseline_rewards": {}, "n_evaluations": 1, "seconds": 0.0}  # a complete entry (ORACLE_SCHEMA)
    monkeypatch.setattr(oracle, "compute_oracle", lambda key, payload: {"key": key, **payload, **result})
    conditions = [{"mu": 0.01, "Omega": 10.0}, {"mu": 0.05, "Omega": 1.0}]
    quiet = oracle.OraclePolicy(cache_dir=tmp_path)
    assert quiet.prefetch(conditions[:1], _Serial()) == 1
    assert capsys.readouterr().err == ""  # progress off by default
    loud = oracle.OraclePolicy(cache_dir=tmp_path, progress=True)
    assert loud.prefetch(conditions, _Serial()) == 1  # the first one is cached now
    err = capsys.readouterr().err
    assert "[oracle] searching the best constant gains on 1 of 2 conditions" in err and str(tmp_path) in err
    assert "oracle: 100%" in err and "1/1" in err  # the bar, on stderr
    assert loud.prefetch(conditions, _Serial()) == 0
    assert capsys.readouterr().err == ""  # nothing to search: nothing said


def test_the_action_parametrisation_is_not_in_the_key():
    """Candidates act with absolute actions in their own family: a residual id's searches are the
    absolute id's (one cache entry), while an argument the search depends on is keyed."""
    box = {"c2_range": [1.1, 8.0], "m_range": [1.1, 8.0]}
    absolute = oracle_request(CONDITION, env_kwargs=box)[0]
    residual = oracle_request(CONDITION, env_kwargs={**box, "controller": "hybrid", "actions": "residual",
                                                     "observation": "measured"})[0]
    assert residual == absolute
    assert oracle_request(CONDITION, env_kwargs={**box, "m_range": [1.1, 9.0]})[0] != absolute
