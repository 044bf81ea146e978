r"""Richardson's extrapolation over levels of halved steps whose error is a known power series.

With :math:`Q_h = Q + a_1 h^{p_1} + a_2 h^{p_2} + \dots`, one column of the table eliminates one term:

.. math:: Q^{(k)}_{h/2} = \frac{2^{p_k} Q^{(k-1)}_{h/2} - Q^{(k-1)}_h}{2^{p_k} - 1},

and the difference of a column's last two entries estimates the error of its last one,
:math:`|Q^{(k)}_{h/2} - Q^{(k)}_h| / (2^{p_{k+1}} - 1)` for a remainder of order :math:`p_{k+1}`
(a bound if the remainder's order is at least that). The arithmetic is in numba (:func:`eliminate`,
:func:`extrapolated`), so that the locked levels (:mod:`.phase_lock`) extrapolate inside their call.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["richardson_table", "extrapolate", "eliminate", "extrapolated"]


@njit(cache=True, error_model="numpy")
def eliminate(prev, p):
    """The next column of the table from ``prev`` (levels, k): the term of exponent ``p`` eliminated."""
    f = 2.0 ** p
    return (f * prev[1:] - prev[:-1]) / (f - 1.0)


@njit(cache=True, error_model="numpy")
def extrapolated(values, exponents, next_order):
    """(value (k,), absolute error (k,), column) of the levels ``values`` (levels >= 2, k): see
    :func:`extrapolate`."""
    col = values.copy()
    k = min(exponents.shape[0], values.shape[0] - 2)
    for j in range(k):
        col = eliminate(col, exponents[j])
    p = exponents[k] if k < exponents.shape[0] else next_order
    return col[-1].copy(), np.abs(col[-1] - col[-2]) / (2.0 ** p - 1.0), k


def _levels_2d(values) -> np.ndarray:
    a = np.asarray(values, dtype=float)
    return a.reshape(a.shape[0], -1)


def richardson_table(values, exponents) -> list[np.ndarray]:
    """The columns of the table for ``values`` (levels first, coarse to fine; any trailing shape): column
    k has ``len(values) - k`` entries and the terms of ``exponents[:k]`` eliminated."""
    shape = np.shape(values)[1:]
    cols = [_levels_2d(values)]
    for p in exponents:
        if len(cols[-1]) < 2:
            break
        cols.append(eliminate(cols[-1], float(p)))
    return [c.reshape((c.shape[0],) + shape) for c in cols]


def extrapolate(values, exponents, next_order: float):
    """(value, estimated absolute error, column) from the levels ``values``: the last entry of the column
    with the most terms eliminated that still has two entries, and its error from their difference
    (the remainder's order taken as the next exponent, or ``next_order`` after the last). Needs two levels."""
    if len(values) < 2:
        raise ValueError(f"extrapolation needs at least two levels, got {len(values)}")
    shape = np.shape(values)[1:]
    value, err, k = extrapolated(_levels_2d(values), np.asarray(exponents, dtype=float), float(next_order))
    if not shape:
        return float(value[0]), float(err[0]), k
    return value.reshape(shape), err.reshape(shape), k
