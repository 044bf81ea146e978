"""The public names of ``baselines`` and ``agents``: every ``__all__`` entry exists, appears once, and
none is a function of a lower package exported again (one import path per function)."""

import importlib
import importlib.util
import pkgutil

import pytest

#: package -> the lower packages whose functions it must not re-export
LOWER = {"baselines": ("chatter_gym",), "agents": ("chatter_gym", "baselines")}


def _modules(package):
    if package == "agents" and importlib.util.find_spec("stable_baselines3") is None:
        return []  # agents needs the 'rl' extra
    path = importlib.import_module(package).__path__
    return [package] + [f"{package}.{m.name}" for m in pkgutil.iter_modules(path)]


CASES = [(package, name) for package in LOWER for name in _modules(package)]


@pytest.mark.parametrize(("package", "name"), CASES)
def test_every_public_name_exists_once_and_is_its_own(package, name):
    module = importlib.import_module(name)
    assert len(module.__all__) == len(set(module.__all__))
    assert [n for n in module.__all__ if not hasattr(module, n)] == []
    foreign = [n for n in module.__all__
               if getattr(getattr(module, n), "__module__", "").split(".")[0] in LOWER[package]]
    assert foreign == []
