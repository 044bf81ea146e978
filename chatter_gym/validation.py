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

__all__ = ["check_finite", "check_positive", "check_int", "check_coefficients", "coefficient_tuple", "jsonable",
           "non_finite_paths", "positive_array", "real_array", "SCALE_RANGE", "COEFFICIENT_RANGE"]


#: Magnitudes a physical parameter may take (gains, time constants, amplitudes, frequencies):
#: beyond them products and powers in the closed forms over- or underflow, so such inputs are
#: refused rather than answered (a denormal hysteresis is not a model of anything).
SCALE_RANGE = (1e-50, 1e50)
#: Magnitudes a non-zero polynomial coefficient may take.
COEFFICIENT_RANGE = (1e-100, 1e100)


def check_finite(name: str, value: Any) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` if it is not a finite real number.

    Text, bytes, booleans and complex numbers are refused rather than converted: ``"1"`` or
    ``True`` for a gain is a mistake to report, not a number to guess."""
    if isinstance(value, (str, bytes, bool, np.bool_, complex, np.complexfloating)):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a finite real number, got {value!r}") from None
    if not math.isfinite(x):
        raise ValueError(f"{name} must be a finite real number, got {value!r}")
    return x


def check_positive(name: str, value: Any, *, allow_zero: bool = False) -> float:
    """Return ``value`` as a float, or raise ``ValueError`` unless it is > 0 (>= 0) and, if not
    zero, within :data:`SCALE_RANGE`."""
    x = check_finite(name, value)
    if x < 0 or (x == 0 and not allow_zero):
        bound = ">= 0" if allow_zero else "> 0"
        raise ValueError(f"{name} must be finite and {bound}, got {value!r}")
    lo, hi = SCALE_RANGE
    if x != 0 and not lo <= x <= hi:
        zero = "0 or " if allow_zero else ""
        raise ValueError(f"{name} must be {zero}in [{lo:g}, {hi:g}] (out-of-scale values are not modelled), "
                         f"got {value!r}")
    return x


def check_coefficients(name: str, coeffs: Any) -> tuple[float, ...]:
    """Polynomial coefficients (highest power first) as floats, leading zeros stripped; text,
    booleans, complex values, non-finite or out-of-scale (:data:`COEFFICIENT_RANGE`) ones refused."""
    if type(coeffs) is tuple and coeffs and all(type(c) is float for c in coeffs):
        valid = _valid_float_coefficients(coeffs)  # the common case, without numpy (env resets build loops)
        if valid is not None:
            return valid
    if isinstance(coeffs, (str, bytes)):
        raise ValueError(f"{name} must be a sequence of numbers (highest power first), got the text {coeffs!r}")
    raw = np.atleast_1d(np.asarray(coeffs, dtype=object)).ravel()
    if any(isinstance(c, (str, bytes, bool, np.bool_)) for c in raw):
        raise ValueError(f"{name} must be a sequence of real numbers, got {coeffs!r}")
    if any(isinstance(c, (complex, np.complexfloating)) and c.imag != 0 for c in raw):
        raise ValueError(f"{name} must have real coefficients, got complex {coeffs!r}")
    try:
        arr = np.array([float(np.real(c)) for c in raw], dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a sequence of real numbers, got {coeffs!r}") from None
    if arr.size == 0 or not np.all(np.isfinite(arr)):
        raise ValueError(f"{name} must be a non-empty list of finite coefficients, got {coeffs!r}")
    nz = np.flatnonzero(arr)
    if nz.size == 0:
        raise ValueError(f"{name} must have a non-zero coefficient, got {coeffs!r}")
    lo, hi = COEFFICIENT_RANGE
    mags = np.abs(arr[nz])
    if mags.min() < lo or mags.max() > hi:
        raise ValueError(f"{name}: every non-zero coefficient must have a magnitude in [{lo:g}, {hi:g}], "
                         f"got {tuple(float(c) for c in arr)}")
    return tuple(float(c) for c in arr[nz[0]:])


def _valid_float_coefficients(coeffs: tuple[float, ...]) -> tuple[float, ...] | None:
    """:func:`check_coefficients` of a tuple of floats that passes every check, else ``None``
    (the general path then raises its message)."""
    lo, hi = COEFFICIENT_RANGE
    first = None
    for j, c in enumerate(coeffs):
        if not math.isfinite(c):
            return None
        if c != 0:
            if not lo <= abs(c) <= hi:
                return None
            if first is None:
                first = j
    return None if first is None else coeffs[first:]


def coefficient_tuple(name: str, coeffs: Any) -> tuple:
    """A coefficient argument as a tuple, refusing text (``tuple("25")`` would be ``("2", "5")``)."""
    if isinstance(coeffs, (str, bytes)):
        raise ValueError(f"{name} must be a sequence of numbers (highest power first), got the text {coeffs!r}")
    return tuple(np.atleast_1d(np.asarray(coeffs, dtype=object)).ravel())


def real_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array, or a ``ValueError`` naming ``name``: text and complex values are
    refused, not cast (numpy would read ``"1"`` as 1.0 and drop an imaginary part with a warning)."""
    if isinstance(value, (str, bytes)) or np.iscomplexobj(value):
        raise ValueError(f"{name} must be a real number or an array of them, got {value!r}")
    try:
        return np.asarray(value, dtype=float)
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a real number or an array of them, got {value!r}") from None


def positive_array(name: str, value: Any) -> np.ndarray:
    """``value`` as a float array (:func:`real_array`), or a ``ValueError`` naming ``name`` unless every
    element is finite and > 0."""
    x = real_array(name, value)
    if not np.all(np.isfinite(x) & (x > 0)):
        raise ValueError(f"{name} must be finite and > 0 everywhere, got {value!r}")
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


def non_finite_paths(x: Any, path: str = "") -> list[str]:
    """Dotted paths of the non-finite floats in ``x`` (the values :func:`jsonable` turns into None).

    >>> non_finite_paths({"A": float("inf"), "s": [1.0, float("nan")]})
    ['A', 's[1]']
    """
    if isinstance(x, (float, np.floating)):
        return [] if math.isfinite(x) else [path or "value"]
    if isinstance(x, Mapping):
        return [p for k, v in x.items() for p in non_finite_paths(v, f"{path}.{k}" if path else str(k))]
    if isinstance(x, (list, tuple, np.ndarray)):
        return [p for i, v in enumerate(x) for p in non_finite_paths(v, f"{path}[{i}]")]
    return []
