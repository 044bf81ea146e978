r"""Richardson's extrapolation over levels of halved steps whose error is a known power series.

With :math:`Q_h = Q + a_1 h^{p_1} + a_2 h^{p_2} + \dots`, one column of the table eliminates one term:

.. math:: Q^{(k)}_{h/2} = \frac{2^{p_k} Q^{(k-1)}_{h/2} - Q^{(k-1)}_h}{2^{p_k} - 1},

and the difference of a column's last two entries estimates the error of its last one,
:math:`|Q^{(k)}_{h/2} - Q^{(k)}_h| / (2^{p_{k+1}} - 1)` for a remainder of order :math:`p_{k+1}`
(a bound if the remainder's order is at least that).
"""

from __future__ import annotations

import numpy as np

__all__ = ["richardson_table", "extrapolate"]


def richardson_table(values, exponents) -> list[np.ndarray]:
    """The columns of the table for ``values`` (levels first, coarse to fine; any trailing shape): column
    k has ``len(values) - k`` entries and the terms of ``exponents[:k]`` eliminated."""
    cols = [np.asarray(values, dtype=float)]
    for p in exponents:
        prev = cols[-1]
        if len(prev) < 2:
            break
        f = 2.0 ** p
        cols.append((f * prev[1:] - prev[:-1]) / (f - 1.0))
    return cols


def extrapolate(values, exponents, next_order: float):
    """(value, estimated absolute error, column) from the levels ``values``: the last entry of the column
    with the most terms eliminated that still has two entries, and its error from their difference
    (the remainder's order taken as the next exponent, or ``next_order`` after the last). Needs two levels."""
    if len(values) < 2:
        raise ValueError(f"extrapolation needs at least two levels, got {len(values)}")
    cols = richardson_table(values, exponents)
    k = min(len(exponents), len(values) - 2)
    p = exponents[k] if k < len(exponents) else next_order
    col = cols[k]
    return col[-1], np.abs(col[-1] - col[-2]) / (2.0 ** p - 1.0), k
