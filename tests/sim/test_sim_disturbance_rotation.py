"""Phases by rotation (sim/_kernel/field.py ``_anchors`` / ``_rotated`` / ``_harmonic_at``, and the
fast paths' ``fast._harmonic_stages``): in the careful step F and the first harmonic's (sin, cos) at
the stages of a sub-step are the phasors at the sub-step's start rotated by the stage's angle, by
the Taylor series of sin and cos up to ``ROTATION_TAYLOR`` and by math.sin / math.cos beyond.
Checked against the sine of the anchor's phase plus the rotation, at delta = 0 against the direct
sine bit for bit (the value at an event time, where every path starts), and against the direct
sine at the stage time to the phases' own rounding."""

import math

import numpy as np
import pytest

from chatter_gym.sim._kernel import layout
from chatter_gym.sim._kernel.fast import _harmonic_half_step, _harmonic_stages
from chatter_gym.sim._kernel.field import ROTATION_TIERS, _anchors, _harmonic_at, _rotated

EPS = np.finfo(float).eps
TWO_PI = 2.0 * math.pi


def _anchor(alpha, om, ph, t):
    """The disturbance's anchor (the harmonic's off)."""
    return _anchors(alpha, om, ph, t, 0, 0.0, 0.0)[0]


def _cases(n, seed):
    rng = np.random.default_rng(seed)
    for _ in range(n):
        yield 10 ** rng.uniform(-3, 3), 10 ** rng.uniform(-2, 3), rng.uniform(-3, 3), rng.uniform(0, 100)


@pytest.mark.parametrize("x", [0.0, 1e-300, 1e-9, 0.3, -0.7, 1.5, -3.0, 40.0]
                         + [s * math.nextafter(b, e) for b in ROTATION_TIERS for e in (0.0, 2.0) for s in (1, -1)])
def test_rotation_is_the_sine_of_the_phase_sum(x):
    """Within 3 ulps of alpha sin(theta + x), theta the anchor's phase, on both sides of each bound
    of the series' lengths and of the Taylor range: the first omitted terms are below 2^-60 there,
    so only rounding is left (an ulp of theta + x, which the reference rounds to; theta is kept
    within [-pi, pi])."""
    worst = 0.0
    rng = np.random.default_rng(1)
    for _ in range(2000):
        alpha, om, theta = 10 ** rng.uniform(-3, 3), 10 ** rng.uniform(-2, 3), rng.uniform(-math.pi, math.pi)
        anc = _anchor(alpha, om, theta, 0.0)  # phase om * 0 + theta = theta exactly
        delta = x / om
        ref = alpha * math.sin(theta + om * delta)
        worst = max(worst, abs(_rotated(anc, delta) - ref) / alpha / max(1.0, abs(theta) + abs(x)))
    assert worst <= 3 * EPS, worst / EPS


def test_no_rotation_is_the_direct_sine_bit_for_bit():
    for alpha, om, ph, t in _cases(2000, 2):
        direct = alpha * math.sin(om * t + ph)
        assert _rotated(_anchor(alpha, om, ph, t), 0.0) == direct
        assert _anchor(alpha, om, ph, t)[0] == direct


def test_zero_and_constant_disturbances():
    assert _rotated(_anchor(0.0, 10.0, 0.3, 5.0), 1e-3) == 0.0
    # Omega = 0: the constant alpha sin(phase), whatever delta
    assert _rotated(_anchor(2.0, 0.0, 0.3, 5.0), 7.0) == 2.0 * math.sin(0.3)


def test_agrees_with_the_direct_sine_to_the_phase_rounding():
    """Against alpha sin(Omega (t + delta) + phase) at the stage time: the two differ by what the
    phases round to (an ulp or so of |Omega t| + |phase| each, up to 1e5 rad here), no more."""
    rng = np.random.default_rng(3)
    for alpha, om, ph, t in _cases(3000, 4):
        d = rng.uniform(-1.5, 1.5) / om
        gap = abs(_rotated(_anchor(alpha, om, ph, t), d) - alpha * math.sin(om * (t + d) + ph)) / alpha
        assert gap <= 4 * EPS * (abs(om * t) + abs(ph) + 2.0), (alpha, om, ph, t, d)


def test_harmonic_phase_by_rotation():
    """The careful step's harmonic (sin, cos) at ta + delta against the direct ones of
    2 pi (ta + delta - tmark) / tprev; at delta = 0 (and with the harmonic off) the direct bits."""
    rng = np.random.default_rng(5)
    for _ in range(3000):
        tprev = 10 ** rng.uniform(-4, 1)
        tmark = rng.uniform(0, 100)
        ta = tmark + rng.uniform(0, 1.5) * tprev
        d = rng.uniform(0, 0.2) * tprev
        han = _anchors(0.0, 0.0, 0.0, ta, layout.ACC_H, tmark, tprev)[1]
        phi0 = TWO_PI * (ta - tmark) / tprev
        assert _harmonic_at(han, 0.0) == (math.sin(phi0), math.cos(phi0))
        phi = TWO_PI * (ta + d - tmark) / tprev
        hs, hc = _harmonic_at(han, d)
        # the direct phase rounds (ta + d - tmark) to an ulp of ta: up to |phi| ulp(ta) / (ta - tmark)
        tol = 4 * EPS * (1.0 + abs(phi) * (1.0 + ta / max(ta - tmark, 1e-300)))
        assert abs(hs - math.sin(phi)) <= tol and abs(hc - math.cos(phi)) <= tol
    assert _anchors(0.0, 0.0, 0.0, 3.0, layout.ACC_Q | layout.ACC_R, 1.0, 0.5)[1] == (0.0, 1.0, 0.0)


def test_fast_path_harmonic_stays_on_the_direct_phase():
    """The fast paths rotate the harmonic's phasor by half steps and take it again directly every
    _RESYNC steps: over three resync spans it stays within ~_RESYNC roundings of the direct one
    (whose phase itself rounds t - tmark to an ulp of t)."""
    acc = layout.ACC_H
    for tprev, h, tmark in ((0.0628, 0.0628 / 32, 3.0), (1e-3, 1e-3 / 23, 1e3), (2.0, 0.2, 0.0)):
        hsh, hch = _harmonic_half_step(acc, h, tprev)
        hp1, hsync = (0.0, 1.0), 0
        t0 = tmark + 0.3 * tprev
        for k in range(3 * layout._RESYNC):
            ta = t0 + k * h
            hph, hp1, hsync = _harmonic_stages(hp1[0], hp1[1], hsync, ta, acc, tmark, tprev, hsh, hch)
            for (s, c), t in ((hph, ta + 0.5 * h), (hp1, ta + h)):
                phi = TWO_PI * (t - tmark) / tprev
                tol = 8 * layout._RESYNC * EPS + 4 * EPS * abs(phi) * (1.0 + t / (t - tmark))
                assert abs(s - math.sin(phi)) <= tol and abs(c - math.cos(phi)) <= tol, (tprev, k)
    assert _harmonic_half_step(layout.ACC_Q, 0.1, 0.0) == (0.0, 1.0)  # off: tprev is no period
