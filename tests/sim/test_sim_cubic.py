"""The Hermite cubic's extremum and root (``sim/_kernel/events.py``): the closed-form extremum is the
bisection's point, and the safeguarded Newton's root is a root to rounding, on random cubics of a
step and on the edge cases of their formulas."""

import numpy as np
import pytest
from hypothesis import assume, given, settings
from hypothesis import strategies as st

from chatter_gym.sim._kernel.events import _bisected_extremum, _cubic_extremum, _cubic_root, _hermite

RNG = np.random.default_rng(20261225)


def _p(c, x):
    c0, c1, c2, c3 = c
    return c0 + x * (c1 + x * (c2 + x * c3))


def _dp(c, x):
    _, c1, c2, c3 = c
    return c1 + x * (2.0 * c2 + 3.0 * c3 * x)


def _extremum_cases():
    """Hermite cubics of a step whose rate changes sign inside it (as _track_extrema and _dip_below
    call it): random ends and rates, then the edge cases (a nearly linear and an exactly linear
    rate, a rate that changes sign next to an end)."""
    cases = []
    for _ in range(2000):
        sa, sb = RNG.normal(size=2)
        da = RNG.uniform(0.01, 3.0) * RNG.choice([-1.0, 1.0])
        db = -np.sign(da) * RNG.uniform(0.01, 3.0)
        cases.append(_hermite(sa, da, sb, db, 1.0))
    cases.append(_hermite(0.0, 1.0, 0.0, -1.0, 1.0))  # c3 = 0 exactly: p' linear
    cases.append(_hermite(0.0, 1.0, 1e-12, -1.0 + 1e-12, 1.0))  # c3 tiny
    cases.append(_hermite(1.0, -1e-9, 1.0, 2.0, 1.0))  # the sign change just after the start
    cases.append(_hermite(1.0, 2.0, 3.0, -1e-9, 1.0))  # and just before the end
    return cases


CASES = _extremum_cases()


@pytest.mark.parametrize("c", CASES[-4:] + CASES[:20])
def test_the_closed_form_extremum_is_the_bisections(c):
    _, c1, c2, c3 = c
    x = _cubic_extremum(*c)
    assert 0.0 <= x <= 1.0
    assert abs(x - _bisected_extremum(c1, c2, c3)) <= 4e-15
    # the rate changes sign there: it is zero to the rounding of its terms
    assert abs(_dp(c, x)) <= 1e-14 * (abs(c1) + 2 * abs(c2) + 3 * abs(c3))


def test_the_closed_form_extremum_on_many_steps():
    errs = []
    for c in CASES:
        x = _cubic_extremum(*c)
        errs.append(abs(x - _bisected_extremum(*c[1:])))
        assert 0.0 <= x <= 1.0
    assert max(errs) <= 4e-15


@settings(max_examples=300, deadline=None)
@given(st.floats(0.001, 10.0), st.floats(-10.0, -0.001), st.floats(-10.0, -0.001), st.floats(-10.0, 10.0),
       st.floats(0.05, 1.0))
def test_the_root_is_a_root_to_rounding(ga, gb, da, db, xhi):
    """g from ga > 0 at the start to gb < 0 (the event's trial step), any rates at the ends; the root
    on [0, xhi] (xhi < 1 after a dip) where p changes sign there."""
    c = _hermite(ga, da, gb, db, 1.0)
    assume(_p(c, xhi) <= 0.0)
    x = _cubic_root(*c, 0.0, xhi)
    assert 0.0 < x <= xhi
    scale = abs(c[0]) + abs(c[1]) + abs(c[2]) + abs(c[3])
    # a root to rounding: p is zero within a few ulps of its terms, or changes sign within an ulp
    assert abs(_p(c, x)) <= 1e-14 * scale or _p(c, x - 2e-16) * _p(c, x + 2e-16) <= 0.0


def test_the_root_of_a_step_is_the_cubics_own():
    """The one root in [0, 1] of a trial step's cubic, against numpy's eigenvalue roots."""
    c = _hermite(1.0, -0.5, -0.4, -2.5, 1.0)  # p = 1 - 0.5 x - 0.7 x^2 - 0.2 x^3
    x = _cubic_root(*c, 0.0, 1.0)
    roots = np.roots([c[3], c[2], c[1], c[0]])
    ref = [r.real for r in roots if abs(r.imag) < 1e-12 and 0.0 <= r.real <= 1.0]
    assert len(ref) == 1
    r = ref[0] - _p(c, ref[0]) / _dp(c, ref[0])  # numpy's root polished by one Newton step
    assert x == pytest.approx(r, abs=1e-15)
