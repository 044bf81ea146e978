"""The oracle cache key hashes whole source directories: any file the reward depends on counts."""

import shutil
from pathlib import Path

import pytest

from baselines.oracle import PHYSICS_SOURCES, physics_fingerprint

ROOT = Path(__file__).resolve().parents[2]


@pytest.fixture
def tree(tmp_path):
    for entry in PHYSICS_SOURCES:
        src, dst = ROOT / entry, tmp_path / entry
        dst.parent.mkdir(parents=True, exist_ok=True)
        if src.is_dir():
            shutil.copytree(src, dst, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copy(src, dst)
    return tmp_path


def test_the_fingerprint_is_of_the_sources(tree):
    assert physics_fingerprint(tree) == physics_fingerprint(ROOT)


@pytest.mark.parametrize("path", ["chatter_gym/hb/design.py", "chatter_gym/envs/conditions.py",
                                  "chatter_gym/envs/vector.py", "chatter_gym/params.py",
                                  "chatter_gym/sim/_kernel/careful.py", "baselines/rollout.py"])
def test_a_change_to_any_physics_source_changes_the_key(tree, path):
    before = physics_fingerprint(tree)
    with open(tree / path, "a") as fh:
        fh.write("\n# changed\n")
    assert physics_fingerprint(tree) != before


def test_a_new_module_in_a_physics_directory_changes_the_key(tree):
    before = physics_fingerprint(tree)
    (tree / "chatter_gym/sim/new_module.py").write_text("X = 1\n")
    assert physics_fingerprint(tree) != before
