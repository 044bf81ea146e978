"""The public names of ``baselines``: every ``__all__`` entry exists, and the package does not
re-export what ``chatter_gym`` already exports (one import path per function)."""

import importlib
import pkgutil

import pytest

import baselines

MODULES = ["baselines"] + [f"baselines.{m.name}" for m in pkgutil.iter_modules(baselines.__path__)]


@pytest.mark.parametrize("name", MODULES)
def test_every_public_name_exists(name):
    module = importlib.import_module(name)
    assert len(module.__all__) == len(set(module.__all__))
    assert [n for n in module.__all__ if not hasattr(module, n)] == []


@pytest.mark.parametrize("name", MODULES)
def test_no_public_name_is_a_library_function_under_another_path(name):
    module = importlib.import_module(name)
    foreign = [n for n in module.__all__ if getattr(getattr(module, n), "__module__", "").startswith("chatter_gym")]
    assert foreign == []
