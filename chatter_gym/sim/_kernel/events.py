"""Switching events and extrema: event functions of the modes, Hermite cubics on a step."""

from __future__ import annotations

from numba import njit

from .field import _o_ctrl
from .law import event_fn, next_mode
from .layout import _MAX_BISECTIONS, _MAX_CUBIC_NEWTON, C_B, C_EPS, CUBIC_ROOT_XTOL, CUBIC_XTOL, M_MAX, M_MIN, M_SUP


@njit(cache=True, error_model="numpy", inline="always")
def _event_fn(mode, sig, P, n):
    """:func:`~chatter_gym.sim._kernel.law.event_fn` of the loop with parameter vector P."""
    ok = _o_ctrl(n)
    return event_fn(mode, sig, P[ok + C_EPS], P[ok + C_B])


@njit(cache=True, error_model="numpy", inline="always")
def _next_mode(mode, sig, P, n):
    """:func:`~chatter_gym.sim._kernel.law.next_mode` of the loop with parameter vector P."""
    return next_mode(mode, sig, P[_o_ctrl(n) + C_EPS])


@njit(cache=True, error_model="numpy")
def _hermite(sa, da, sb, db, H):
    """Coefficients of the cubic p(x), x in [0, 1], with p(0)=sa, p(1)=sb, p'=H*d at both ends."""
    c1 = H * da
    c2 = 3.0 * (sb - sa) - 2.0 * H * da - H * db
    c3 = 2.0 * (sa - sb) + H * da + H * db
    return sa, c1, c2, c3


@njit(cache=True, error_model="numpy")
def _cubic_extremum(c0, c1, c2, c3):
    """Point x in (0, 1) where p'(x) = c1 + 2 c2 x + 3 c3 x^2 changes sign (given p'(0) p'(1) < 0)."""
    lo, hi = 0.0, 1.0
    flo = c1
    x = 0.5
    for _ in range(_MAX_BISECTIONS):
        x = 0.5 * (lo + hi)
        fx = c1 + 2.0 * c2 * x + 3.0 * c3 * x * x
        if (fx > 0.0) == (flo > 0.0):
            lo, flo = x, fx
        else:
            hi = x
        if hi - lo < CUBIC_XTOL:
            break
    return x


@njit(cache=True, error_model="numpy")
def _cubic_root(c0, c1, c2, c3, lo, hi):
    """Root of p in [lo, hi] given p(lo) > 0 >= p(hi): Newton safeguarded by bisection."""
    x = 0.5 * (lo + hi)
    for _ in range(_MAX_CUBIC_NEWTON):
        p = c0 + x * (c1 + x * (c2 + x * c3))
        if p > 0.0:
            lo = x
        else:
            hi = x
        dp = c1 + x * (2.0 * c2 + 3.0 * c3 * x)
        xn = x - p / dp if dp != 0.0 else 0.5 * (lo + hi)
        if not (lo < xn < hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) < CUBIC_ROOT_XTOL or hi - lo < CUBIC_ROOT_XTOL:
            x = xn
            break
        x = xn
    return x


@njit(cache=True, error_model="numpy")
def _dip_below(ga, da, gb, db, H):
    """True if the Hermite cubic of g over a step with g > 0 at both ends dips to <= 0, with the
    location of its minimum in [0, 1]."""
    if not (da < 0.0 and db > 0.0):
        return False, 1.0
    c0, c1, c2, c3 = _hermite(ga, da, gb, db, H)
    xm = _cubic_extremum(c0, c1, c2, c3)
    return c0 + xm * (c1 + xm * (c2 + xm * c3)) <= 0.0, xm


@njit(cache=True, error_model="numpy")
def _record_extremum(met, x):
    if abs(x) > met[M_SUP]:
        met[M_SUP] = abs(x)
    if x > met[M_MAX]:
        met[M_MAX] = x
    if x < met[M_MIN]:
        met[M_MIN] = x


@njit(cache=True, error_model="numpy")
def _track_extrema(met, sa, da, sb, db, H):
    """sup |sigma|, max and min over a step: its end point, and the extremum of its Hermite cubic
    when dsigma changes sign inside it."""
    _record_extremum(met, sb)
    if da * db < 0.0:
        c0, c1, c2, c3 = _hermite(sa, da, sb, db, H)
        x = _cubic_extremum(c0, c1, c2, c3)
        _record_extremum(met, c0 + x * (c1 + x * (c2 + x * c3)))
