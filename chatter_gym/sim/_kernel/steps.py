"""Plain steps: the classical RK4 step of one loop on the packed work rows, and a row copy."""

from __future__ import annotations

import numpy as np
from numba import njit

from .field import _rhs
from .layout import R_K2, R_K3, R_K4, R_TMP


@njit(cache=True, error_model="numpy", inline="always")
def _rk4(W, za, fa, zb, ta, H, Fh, F1, P, n, mode, acc, tmark, tprev, hph=None, hp1=None):
    """Classical RK4 step from row za (with f(za) in row fa) into row zb; only the components in
    use are integrated (the accumulators are idle outside the measurement window). ``hph``,
    ``hp1``: the harmonic's (sin, cos) at ta + H/2 and ta + H, or None (see ``field._acc_rates``)."""
    nz = W.shape[1]
    m = nz if acc != 0 else n + 1
    h2 = 0.5 * H
    for q in range(m):
        W[R_TMP, q] = W[za, q] + h2 * W[fa, q]
    _rhs(W, R_TMP, R_K2, P, n, ta + h2, Fh, mode, acc, tmark, tprev, -1.0, hph)
    for q in range(m):
        W[R_TMP, q] = W[za, q] + h2 * W[R_K2, q]
    _rhs(W, R_TMP, R_K3, P, n, ta + h2, Fh, mode, acc, tmark, tprev, -1.0, hph)
    for q in range(m):
        W[R_TMP, q] = W[za, q] + H * W[R_K3, q]
    _rhs(W, R_TMP, R_K4, P, n, ta + H, F1, mode, acc, tmark, tprev, -1.0, hp1)
    h6 = H / 6.0
    for q in range(m):
        W[zb, q] = W[za, q] + h6 * (W[fa, q] + 2.0 * W[R_K2, q] + 2.0 * W[R_K3, q] + W[R_K4, q])
    for q in range(m, nz):
        W[zb, q] = W[za, q]


@njit(cache=True, error_model="numpy")
def _copy_row(W, src, dst):
    for q in range(W.shape[1]):
        W[dst, q] = W[src, q]


@njit(cache=True, error_model="numpy", inline="always")
def _diverged(W, row, n, bound, sig, dsig):
    """The divergence test: sigma or its rate not finite, or a state component q of ``row`` (X and
    v) beyond ``bound[q]`` (NaN counts as beyond; the bounds: see ``LoopBatch.state_bounds``)."""
    if not (np.isfinite(sig) and np.isfinite(dsig)):
        return True
    for q in range(n + 1):
        if not (abs(W[row, q]) <= bound[q]):
            return True
    return False


@njit(cache=True, error_model="numpy", inline="always")
def _diverged3(sig, dsig, x0, x1, x2, v, lim0, lim1, lim2, limv):
    """:func:`_diverged` on the scalars of the 3-state fast path (their bounds lim0 ... limv)."""
    if not (np.isfinite(sig) and np.isfinite(dsig)):
        return True
    return not (abs(x0) <= lim0 and abs(x1) <= lim1 and abs(x2) <= lim2 and abs(v) <= limv)
