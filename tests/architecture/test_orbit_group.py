"""The orbits' tests run on one pytest-xdist worker (conftest.py): the group is asked for, names
paths that exist, and marks what lies under them and nothing else."""

import importlib.util
import tomllib
from pathlib import Path
from types import SimpleNamespace

import pytest

ROOT = Path(__file__).resolve().parents[2]
# the project's own conftest.py, by its path ("conftest" alone may name tests/conftest.py)
_spec = importlib.util.spec_from_file_location("chatter_gym_root_conftest", ROOT / "conftest.py")
conftest = importlib.util.module_from_spec(_spec)
_spec.loader.exec_module(conftest)


class _Item(SimpleNamespace):
    def add_marker(self, mark):
        self.marks.append(mark)


def _groups(path: Path) -> list:
    item = _Item(fspath=path, marks=[])
    conftest.pytest_collection_modifyitems(None, [item])
    return [m.args for m in item.marks if m.name == "xdist_group"]


def test_the_suite_distributes_by_group():
    addopts = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["pytest"]["ini_options"]["addopts"]
    assert "--dist loadgroup" in addopts  # without it, -n ignores the xdist_group marks


@pytest.mark.parametrize("path", conftest.ORBIT_TESTS, ids=lambda p: str(p.relative_to(ROOT)))
def test_every_orbit_test_path_exists(path):
    assert path.exists(), f"{path} moved: its tests would leave the orbits' worker"


def test_the_orbits_tests_share_one_group_and_the_others_none():
    inside = [ROOT / "tests/orbits/test_orbits_compiled.py", ROOT / "tests/fuzz/test_fuzz_orbits.py",
              ROOT / "chatter_gym/orbits/_compiled/orbit.py", ROOT / "studies/orbits/README.md"]
    outside = [ROOT / "tests/sim/test_sim_scalar_path.py", ROOT / "tests/fuzz/test_fuzz_env.py",
               ROOT / "chatter_gym/sim/batch.py", ROOT / "tests/orbits_elsewhere.py"]
    assert all(_groups(p) == [("orbits",)] for p in inside)
    assert all(_groups(p) == [] for p in outside)
