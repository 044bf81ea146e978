"""`pip install "chatter-gym[all]"` installs every extra: `all` names each of the others."""

from pathlib import Path

import pytest

tomllib = pytest.importorskip("tomllib")  # Python >= 3.11
from packaging.requirements import Requirement  # noqa: E402 - a dependency of pytest

PYPROJECT = Path(__file__).resolve().parents[2] / "pyproject.toml"


def test_the_all_extra_is_the_union_of_the_extras():
    project = tomllib.loads(PYPROJECT.read_text())["project"]
    extras = project["optional-dependencies"]
    refs = [Requirement(r) for r in extras["all"]]
    assert all(r.name == project["name"] for r in refs), "`all` refers to this package's extras only"
    named = set().union(*(r.extras for r in refs))
    assert named == set(extras) - {"all"}, f"`all` misses {sorted(set(extras) - {'all'} - named)}"
