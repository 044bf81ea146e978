"""Switching events and extrema: event functions of the modes, Hermite cubics on a step."""

from __future__ import annotations

import math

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
    """Point x in (0, 1) where p'(x) = c1 + 2 c2 x + 3 c3 x^2 changes sign (given p'(0) p'(1) < 0).

    The quadratic p' has exactly one root in (0, 1) then: the root formula that avoids cancellation
    (the smaller root as c / q), a few ulps from the root, in place of ~50 halvings (the hot loop
    takes two extrema a measured period; their cost: ``python -m studies.kernel_convergence.cubic_cost``).
    Bisection where rounding leaves neither root, or both, in [0, 1]."""
    a, b = 3.0 * c3, 2.0 * c2
    if a != 0.0:
        q = -0.5 * (b + math.copysign(math.sqrt(max(b * b - 4.0 * a * c1, 0.0)), b))
        x1 = q / a
        x2 = c1 / q if q != 0.0 else x1
        in1, in2 = 0.0 <= x1 <= 1.0, 0.0 <= x2 <= 1.0
        if in1 != in2:
            return x1 if in1 else x2
    elif b != 0.0:
        x = -c1 / b
        if 0.0 <= x <= 1.0:
            return x
    return _bisected_extremum(c1, c2, c3)


@njit(cache=True, error_model="numpy")
def _bisected_extremum(c1, c2, c3):
    """:func:`_cubic_extremum` by bisection to CUBIC_XTOL."""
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
    """Root of p in [lo, hi] given p(lo) > 0 >= p(hi): Newton from the midpoint, safeguarded by
    bisection, until p is 0 or an update is within CUBIC_ROOT_XTOL (a few ulps of x in [0, 1]).
    A tolerance below an ulp, or an iterate where p = 0 taken as a bracket's end, would halve a
    bracket around the root already found for ~10 more iterations
    (``python -m studies.kernel_convergence.cubic_cost``). The start stays the midpoint: where a
    trial's cubic has three roots in the step, as in real sliding, the secant's root may lead Newton
    to another (tests/sim/test_sim_cli_limits.py)."""
    x = 0.5 * (lo + hi)
    for _ in range(_MAX_CUBIC_NEWTON):
        p = c0 + x * (c1 + x * (c2 + x * c3))
        if p == 0.0:  # the root to rounding (as a bracket's end, Newton's next iterate would be refused)
            return x
        if p > 0.0:
            lo = x
        else:
            hi = x
        dp = c1 + x * (2.0 * c2 + 3.0 * c3 * x)
        xn = x - p / dp if dp != 0.0 else 0.5 * (lo + hi)
        if not (lo <= xn <= hi):
            xn = 0.5 * (lo + hi)
        if abs(xn - x) <= CUBIC_ROOT_XTOL or hi - lo <= CUBIC_ROOT_XTOL:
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
