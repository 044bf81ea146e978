"""The checks every constructor uses, and the one JSON cleaner.

Bad input raises :class:`ValueError` naming the parameter and its valid range, at construction
time (so a bad value never reaches a numba kernel, where it would surface as a silent NaN).

>>> check_int("n_envs", 4, 1)
4
>>> check_int("n_envs", True, 1)
Traceback (most recent call last):
...
ValueError: n_envs must be an integer >= 1, got True
>>> jsonable({"A": float("nan"), "z": 1j, "w": (np.float64(2.5), np.int64(3))})
{'A': None, 'z': {'re': 0.0, 'im': 1.0}, 'w': [2.5, 3]}
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["check_finite", "check_positive", "check_int", "jsonable"]


def check_finite(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` if it is not a finite real."""
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return x


def check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` unless it is finite and > 0 (>= 0)."""
    x = check_finite(name, value)
    if x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    return x


def check_int(name: str, value: Any, lo: int, *, allow_none: bool = False) -> int | None:
    """Return ``value`` as an int, or raise ``ValueError`` unless it is an integer >= ``lo`` (a
    bool is not an integer here; ``None`` passes through if ``allow_none``)."""
    if allow_none and value is None:
        return None
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        none = "None or " if allow_none else ""
        raise ValueError(f"{name} must be {none}an integer >= {lo}, got {value!r}")
    return int(value)


def jsonable(x: Any) -> Any:
    """``x`` with every non-finite float as None, complex as ``{"re", "im"}``, numpy scalars and
    arrays as Python numbers and lists, tuples as lists and mapping keys as strings."""
    if isinstance(x, float):
        return float(x) if math.isfinite(x) else None
    if isinstance(x, complex):
        return {"re": jsonable(x.real), "im": jsonable(x.imag)}
    if isinstance(x, Mapping):
        return {str(k): jsonable(v) for k, v in x.items()}
    if isinstance(x, (list, tuple, np.ndarray)):
        return [jsonable(v) for v in x]
    if isinstance(x, np.generic) and not isinstance(x, np.bool_):
        return jsonable(x.item())
    return x
