"""The public names of ``agents``: every ``__all__`` entry exists and none is a library function
under a second import path."""

import importlib
import pkgutil

import pytest

pytest.importorskip("stable_baselines3")

import agents  # noqa: E402

MODULES = ["agents"] + [f"agents.{m.name}" for m in pkgutil.iter_modules(agents.__path__)]


@pytest.mark.parametrize("name", MODULES)
def test_every_public_name_exists(name):
    module = importlib.import_module(name)
    assert len(module.__all__) == len(set(module.__all__))
    assert [n for n in module.__all__ if not hasattr(module, n)] == []
    foreign = [n for n in module.__all__ if getattr(getattr(module, n), "__module__", "").split(".")[0]
               in ("chatter_gym", "baselines")]
    assert foreign == []
