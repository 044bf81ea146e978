r"""The sweep spec's schema: one strict type (and range) per key, checked before any work.

Every value of a spec is checked against the type of its key before the spec expands (a boolean
is not a number, text is not a boolean, ``[]`` is not "the default"), and every refusal is a
:class:`SpecError` naming the file, the key path (``studies[0].grid.c1.linspace[2]``), the value
and what is valid. Integer settings that size work or memory (``windows``, ``max_windows``,
``actuator_order``, the oracle's budget, ...) have an upper bound too (:data:`INT_RANGES`), so one
point cannot allocate gigabytes; the number of points is bounded by :data:`MAX_POINTS`.

>>> check_param("disturbed", "no", "fixed.disturbed")
Traceback (most recent call last):
...
chatter_gym.sweep.schema.SpecError: fixed.disturbed: expected true or false, got 'no' (str)
>>> check_param("windows", 10**9, "fixed.windows")
Traceback (most recent call last):
...
chatter_gym.sweep.schema.SpecError: fixed.windows: expected an integer in [1, 1000], got 1000000000 (int)
>>> component_name("../x", "name")  # doctest: +ELLIPSIS
Traceback (most recent call last):
...
chatter_gym.sweep.schema.SpecError: name: must be one path component (...), got '../x' (str)
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import Any

import numpy as np

__all__ = ["INT_RANGES", "MAX_POINTS", "PARAMETER_TYPES", "SpecError", "check_param", "check_params",
           "component_name", "describe"]

#: The most points a spec may expand to unless it sets ``max_points`` (a spec's points are counted
#: from its axes' lengths before anything is expanded). A point costs about 0.1-1 s of one core,
#: so this is a day of a small machine; beyond it a typo (``n = 100000`` on two axes) is likelier.
MAX_POINTS = 100_000

#: Integer parameters and their inclusive ranges. The upper bounds keep one point's memory and
#: time sane (``windows`` sizes an array per point: 10**9 of them is 8 GB); they are far beyond
#: what the defaults need (``windows`` 10, ``max_windows`` 200, ``actuator_order`` 2).
INT_RANGES = {"actuator_order": (0, 20), "windows": (1, 1000), "max_windows": (1, 100_000), "seed": (0, 2**32 - 1),
              "n_episodes": (1, 1000), "max_episode_steps": (1, 100_000)}
#: ``oracle_budget`` fields (``baselines.oracle.OracleBudget``) and their ranges.
BUDGET_RANGES = {"grid": (2, 50), "fosmc_grid": (2, 200), "maxfev": (0, 10_000), "fosmc_maxfev": (0, 10_000),
                 "finalists": (1, 100)}
#: ``dt_factor`` scales the simulator's step: below 1e-3 a point costs 1000 times more steps.
DT_FACTOR_RANGE = (1e-3, 10.0)
_CHOICES = {"plant": ("integrator",), "controller": ("sta", "fosmc", "pfsm"), "hb_constant": ("exact", "paper")}
_REALS = ("mu", "alpha", "Omega", "mu_Omega", "k1", "c1", "k2", "c2", "rho", "M", "m", "beta")
_COEFFS = ("plant_num", "plant_den", "actuator_num", "actuator_den")
_MAX_COEFFS = 64


class SpecError(ValueError):
    """A sweep spec that cannot run: ``where`` (the key path), ``detail`` (what is wrong and what is
    valid) and ``file`` (the spec's file, when it was loaded from one)."""

    def __init__(self, where: str, detail: str, file: str | None = None):
        self.where, self.detail, self.file = where, detail, file
        super().__init__(f"{file + ': ' if file else ''}{where + ': ' if where else ''}{detail}")

    def in_file(self, file: str) -> SpecError:
        """The same error, naming ``file``."""
        return SpecError(self.where, self.detail, file)


def describe(value: Any) -> str:
    """``repr`` and type of a value for a message (long values shortened)."""
    r = repr(value)
    return f"{r[:60] + '...' if len(r) > 60 else r} ({type(value).__name__})"


def is_int(v: Any) -> bool:
    """A true integer (a bool is not one)."""
    return isinstance(v, (int, np.integer)) and not isinstance(v, (bool, np.bool_))


def is_real(v: Any) -> bool:
    """A finite real number (a bool is not one, nor text that looks like one)."""
    return (is_int(v) or isinstance(v, (float, np.floating))) and math.isfinite(float(v))


def _int(where: str, v: Any, lo: int, hi: int) -> int:
    if not is_int(v) or not lo <= v <= hi:
        raise SpecError(where, f"expected an integer in [{lo}, {hi}], got {describe(v)}")
    return int(v)


def _real(where: str, v: Any) -> float:
    if not is_real(v):
        raise SpecError(where, f"expected a finite real number, got {describe(v)}")
    return float(v)


def _bool(where: str, v: Any) -> bool:
    if not isinstance(v, (bool, np.bool_)):
        raise SpecError(where, f"expected true or false, got {describe(v)}")
    return bool(v)


def _coefficients(where: str, v: Any) -> None:
    if not isinstance(v, (list, tuple)) or not 1 <= len(v) <= _MAX_COEFFS:
        raise SpecError(where, f"expected a list of 1 to {_MAX_COEFFS} real coefficients (highest power first), "
                               f"got {describe(v)}")
    for i, c in enumerate(v):
        _real(f"{where}[{i}]", c)


def _budget(where: str, v: Any) -> None:
    if not isinstance(v, Mapping):
        raise SpecError(where, f"expected a mapping of OracleBudget fields {sorted(BUDGET_RANGES)}, got {describe(v)}")
    for k, x in v.items():
        if k not in BUDGET_RANGES:
            raise SpecError(f"{where}.{k}", f"unknown OracleBudget field; valid: {sorted(BUDGET_RANGES)}")
        _int(f"{where}.{k}", x, *BUDGET_RANGES[k])


def _dt_factor(where: str, v: Any) -> None:
    lo, hi = DT_FACTOR_RANGE
    if not is_real(v) or not lo <= v <= hi:
        raise SpecError(where, f"expected a real number in [{lo:g}, {hi:g}], got {describe(v)}")


def _choice(name: str):
    def check(where: str, v: Any) -> None:
        if not isinstance(v, str) or v not in _CHOICES[name]:
            raise SpecError(where, f"{name} must be one of {list(_CHOICES[name])}, got {describe(v)}")
    return check


def _ranged(name: str):
    return lambda where, v: _int(where, v, *INT_RANGES[name])


#: The check of every point parameter (the keys of :data:`chatter_gym.sweep.tasks.PARAMETERS`).
#: Signs and magnitudes of the reals are the loop's and controller's own checks (at expansion).
PARAMETER_TYPES = {**{k: _real for k in _REALS}, **{k: _coefficients for k in _COEFFS},
                   **{k: _choice(k) for k in _CHOICES}, **{k: _ranged(k) for k in INT_RANGES},
                   "disturbed": _bool, "dt_factor": _dt_factor, "oracle_budget": _budget}


def check_param(name: str, value: Any, where: str) -> None:
    """Raise :class:`SpecError` unless ``value`` has the type (and range) of parameter ``name``;
    ``None`` means "the default" and is always accepted."""
    if name not in PARAMETER_TYPES:
        raise SpecError(where, f"unknown parameters [{name!r}]; valid: {sorted(PARAMETER_TYPES)}")
    if value is not None:
        PARAMETER_TYPES[name](where, value)


def check_params(point: Any, where: str) -> None:
    """:func:`check_param` of every entry of a mapping of parameters."""
    if not isinstance(point, Mapping):
        raise SpecError(where, f"expected a mapping of parameters, got {describe(point)}")
    for k, v in point.items():
        if not isinstance(k, str):
            raise SpecError(where, f"parameter names are text, got {describe(k)}")
        check_param(k, v, f"{where}.{k}")


def component_name(value: Any, where: str) -> str:
    """``value`` if it can name a file or directory of its own: one path component, so that a spec
    never decides where outside its output directory something is written."""
    bad = (not isinstance(value, str) or not value.strip() or value in (".", "..") or len(value) > 200
           or any(c in value for c in "/\\:") or any(ord(c) < 32 or ord(c) == 127 for c in value))
    if bad:
        raise SpecError(where, "must be one path component (a plain name: no slash, backslash, colon, '..' or "
                               f"control characters), got {describe(value)}")
    return value
