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


@njit(cache=True, error_model="numpy")
def eliminate(prev, p):
    """The next column of the table from ``prev`` (levels, k): the term of exponent ``p`` eliminated."""
    f = 2.0 ** p
    return (f * prev[1:] - prev[:-1]) / (f - 1.0)


@njit(cache=True, error_model="numpy")
def _last_column(values, exponents, next_order):
    """(the column with the most terms eliminated that has two entries, the previous column's last entry,
    terms eliminated, 2^p for the remainder's order p) of the levels ``values``."""
    col = values.copy()
    k = min(exponents.shape[0], values.shape[0] - 2)
    second = col[-1].copy()
    for j in range(k):
        second = col[-1].copy()
        col = eliminate(col, exponents[j])
    p = exponents[k] if k < exponents.shape[0] else next_order
    return col, second, k, 2.0 ** p


@njit(cache=True, error_model="numpy")
def extrapolated(values, exponents, next_order):
    """(value (k,), absolute error (k,), column) of the levels ``values`` (levels >= 2, k): see
    :func:`extrapolate`."""
    col, _, k, f = _last_column(values, exponents, next_order)
    return col[-1].copy(), np.abs(col[-1] - col[-2]) / (f - 1.0), k


#: :func:`guarded`: a last difference shrunk by more than FAST 2^p (an order two above p's) is taken
#: for a near coincidence, not for convergence; differences below NOISE relative, for rounding
FAST, NOISE = 4.0, 1e-13


@njit(cache=True, error_model="numpy")
def guarded(values, exponents, next_order, safety):
    r"""(value (k,), absolute error (k,)) of the levels ``values`` as :func:`extrapolated`, with an error
    estimate that does not trust a single difference. With :math:`f = 2^p` (p the remainder's order),
    :math:`d_1, d_2` the last column's last two differences (latest last) and :math:`\rho = d_1 / d_2`,
    it is ``safety`` times

    * :math:`d_2 / (\min(\rho, f) - 1)` where :math:`f/2 \le \rho \le` :data:`FAST` :math:`f`: the
      differences shrink about as the remainder says (the table's estimate, or the observed ratio's
      where it is slower);
    * :math:`\max(d_2 / (f - 1), d_1 / (f (f - 1)))` where :math:`\rho` is larger: the last entry
      landed close to the one before by chance (the remainder changing sign between the levels:
      :math:`\rho = 444` on a random STA loop, whose entry was 28 times further off than the table
      said), so what the last difference would have been had it shrunk by f;
    * where :math:`\rho < f/2`, and where the column has one difference only, the largest of
      :math:`d_2 / (f - 1)`, :math:`d_1 / (f - 1)` and the last entry less the previous column's (the
      best extrapolant less the second best of the finest levels, as Bulirsch-Stoer's estimate: the
      lower-order one's error, which bounds the higher-order one's where the series does not hold yet).

    Differences below :data:`NOISE` relative count as shrinking (checked on random STA loops:
    studies/orbits/README.md)."""
    col, second, k, f = _last_column(values, exponents, next_order)
    d2 = np.abs(col[-1] - col[-2])
    err = d2 / (f - 1.0)
    if col.shape[0] >= 3:
        d1 = np.abs(col[-2] - col[-3])
        for q in range(err.shape[0]):
            rho = d1[q] / max(d2[q], 1e-300)
            if d1[q] <= NOISE * abs(col[-1, q]):  # rounding: the table's estimate, at rounding level too
                continue
            if rho > FAST * f:  # a near coincidence: what the last difference should have been
                err[q] = max(err[q], d1[q] / (f * (f - 1.0)))
            elif rho >= 0.5 * f:  # shrinking about as the remainder says
                err[q] = d2[q] / (min(rho, f) - 1.0)
            else:  # not yet: the lower-order extrapolant's error too
                err[q] = max(err[q], d1[q] / (f - 1.0), abs(col[-1, q] - second[q]))
    elif k > 0:
        err = np.maximum(err, np.abs(col[-1] - second))
    return col[-1].copy(), safety * err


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
