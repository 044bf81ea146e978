"""Library functions a subcommand's module runs, imported when first used rather than at import.

A subcommand's module is imported to build its parser (``chatter-gym COMMAND --help``), and the
library's heavy modules load numba and scipy on import. :func:`lazy_attributes` gives such a module a
PEP 562 ``__getattr__``: ``module.name`` imports ``name`` from its home on first use and keeps it as
an ordinary attribute, so ``monkeypatch.setattr(module, name, ...)`` still replaces what runs when the
module calls it as ``_self().name``.
"""

from __future__ import annotations

import importlib
import sys
from collections.abc import Callable, Mapping


def lazy_attributes(module: str, homes: Mapping[str, str]) -> Callable[[str], object]:
    """A module-level ``__getattr__`` for ``module``: ``homes`` maps an attribute to the module it
    comes from."""

    def __getattr__(name: str):
        if name not in homes:
            raise AttributeError(f"module {module!r} has no attribute {name!r}")
        value = getattr(importlib.import_module(homes[name]), name)
        setattr(sys.modules[module], name, value)  # later lookups skip this function
        return value

    return __getattr__


def this_module(module: str):
    """The module object ``module`` (to call its lazy attributes through it)."""
    return sys.modules[module]
