"""Phase-locked levels (orbit(method="compiled") for |sigma|^(1/2)): their error series in the step, the
extrapolation's estimate against the true error, and the extrapolation itself on a known series."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy.optimize import brentq

from chatter_gym.orbits import NewtonFailed, orbit
from chatter_gym.orbits._compiled.orbit import _Packed
from chatter_gym.orbits._compiled.extrapolation import extrapolate, guarded, richardson_table
from chatter_gym.orbits._compiled.orbit import LOCKED_STEPS, locks_phase
from chatter_gym.orbits._compiled.phase_lock import EXPONENTS
from chatter_gym.orbits._compiled.phase_lock import SAFETY
from chatter_gym.orbits._start import quasi_linear_state
from chatter_gym.params import FirstOrderSMC, Loop, PowerFractional, SuperTwisting

STA_002 = (Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (0.01, 1.0)), SuperTwisting(0.6, 0.8))
TABLE_II = (Loop.second_order_actuator(0.01), SuperTwisting(1.5 * math.sqrt(10.0), 11.0))
TABLE_V = (Loop.second_order_actuator(0.1768), SuperTwisting(2.127 * math.sqrt(60.0), 66.0))
QTY = ("period", "amplitude", "power", "first_harmonic")




@pytest.mark.parametrize("loop, ctrl", [TABLE_II, TABLE_V, STA_002])
def test_the_locked_estimate_bounds_the_true_error(loop, ctrl):
    """At rtol 1e-6 and 1e-8 the reported error bounds the distance to a fine orbit (rtol 1e-11, itself
    ~1e-12 off: its levels' last extrapolants agree to that)."""
    fine = orbit(loop, ctrl, method="compiled", rtol=1e-11)
    assert max(fine.error.values()) <= 1e-11
    for rtol in (1e-6, 1e-8):
        o = orbit(loop, ctrl, method="compiled", rtol=rtol)
        assert max(o.error.values()) <= rtol
        for k in QTY:
            true = abs(getattr(o, k) / getattr(fine, k) - 1)
            assert true <= o.error[k] + fine.error[k], (rtol, k, true, o.error[k])
            assert true > 1e-3 * o.error[k] or true < 1e-12, (rtol, k, true, o.error[k])  # not a vacuous bound


def test_locked_orbit_is_shootings_in_few_steps():
    """Against shooting's orbit (unlocked levels to max_steps, honest ~1e-9): within the two estimates,
    from at most 1024 steps per half period at rtol 1e-10."""
    loop, ctrl = TABLE_V
    ref = orbit(loop, ctrl)
    o = orbit(loop, ctrl, method="compiled")
    assert o.steps <= 1024 and max(o.error.values()) <= 1e-10
    for k in QTY:
        assert abs(getattr(o, k) / getattr(ref, k) - 1) <= o.error[k] + ref.error[k], k


def test_pfsm_at_one_half_is_locked_too():
    loop = Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (1e-4, 0.01, 1.0))
    ctrl = PowerFractional(1.0, 0.5)
    ref = orbit(loop, ctrl, rtol=1e-8)
    o = orbit(loop, ctrl, method="compiled", rtol=1e-8)
    assert o.steps < ref.steps
    for k in QTY:
        assert abs(getattr(o, k) / getattr(ref, k) - 1) <= o.error[k] + ref.error[k], k


def test_locks_phase_only_for_the_square_root():
    assert locks_phase(SuperTwisting(1.0, 1.0)) and locks_phase(PowerFractional(1.0, 0.5))
    assert not locks_phase(SuperTwisting(1.0, 1.0, rho=1.0 / 3.0)) and not locks_phase(FirstOrderSMC(1.0))


def test_a_locked_start_from_a_far_guess_converges_or_fails_loudly():
    """From the describing-function state at twice the amplitude (Newton from far): the same orbit."""
    loop, ctrl = TABLE_II
    a = orbit(loop, ctrl, method="compiled", rtol=1e-8)
    p = _Packed(loop, ctrl)
    y = quasi_linear_state(p.r.A, p.r.Bu, p.r.C, 2 * a.amplitude, 0.8 * a.frequency, p.has_v)
    b = orbit(loop, ctrl, method="compiled", rtol=1e-8, guess=(y[:-1], y[-1], 1))
    assert b.period == pytest.approx(a.period, rel=1e-8) and b.amplitude == pytest.approx(a.amplitude, rel=1e-7)


@settings(max_examples=40, deadline=None)
@given(st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(-2.0, 2.0), st.floats(0.01, 0.2))
def test_extrapolation_recovers_a_known_series(a, b, c, h0):
    """Q_h = 1 + a h^1.5 + b h^2.5 + c h^4: two eliminations leave 16 c h^4 at the finest h (the factors
    (2^p - 16) / (2^p - 1) of p = 1.5, 2.5), and the estimate (remainder taken as order 3) bounds it."""
    h = h0 / 2.0 ** np.arange(5)
    values = 1.0 + a * h ** 1.5 + b * h ** 2.5 + c * h ** 4
    value, err, col = extrapolate(values, EXPONENTS, 3.0)
    assert col == 2
    true = abs(value - 1.0)
    assert true <= 16.01 * abs(c) * h[-1] ** 4 + 1e-15
    assert true <= err + 1e-15


def test_extrapolation_needs_two_levels():
    with pytest.raises(ValueError, match="two levels"):
        extrapolate([1.0], EXPONENTS, 3.0)
    value, err, col = extrapolate([1.1, 1.05], EXPONENTS, 3.0)  # two levels: no elimination, the raw levels' estimate
    assert col == 0 and value == 1.05 and err == pytest.approx(0.05 / (2 ** 1.5 - 1))


@pytest.mark.parametrize("b", [0.0, -0.2, 1.0])
def test_the_guarded_estimate_bounds_a_remainder_that_changes_sign(b):
    """Q_h = 1 + 0.3 h^1.5 + b h^2.5 + h^3 + e h^3.5 at four levels, e such that the remainder left after
    the two eliminations takes the same value at the last column's two entries: the table's estimate
    (their difference) is ~0 and the error is not; the guarded one (:func:`.extrapolation.guarded`,
    with the locked levels' SAFETY) bounds it."""
    h = 0.1 / 2.0 ** np.arange(4)

    def values(e):
        return 1.0 + 0.3 * h ** 1.5 + b * h ** 2.5 + h ** 3 + e * h ** 3.5

    def last_difference(e):
        col = richardson_table(values(e), EXPONENTS)[2]
        return col[-1] - col[-2]

    e = brentq(last_difference, -100.0, 100.0)
    value, table_err, _ = extrapolate(values(e), EXPONENTS, 3.0)
    g_value, g_err = guarded(values(e)[:, None], np.array(EXPONENTS), 3.0, SAFETY)
    true = abs(value - 1.0)
    assert g_value[0] == value
    assert true > 1e-7 and table_err < 1e-6 * true  # the table alone: fooled
    assert g_err[0] >= true


def test_the_guarded_estimate_is_small_on_an_exact_series():
    """No remainder: the value is exact, the last column's differences vanish (they "shrink as the
    remainder says"), and so, to rounding, does the guarded estimate."""
    h = 0.1 / 2.0 ** np.arange(5)
    values = 1.0 + 0.3 * h ** 1.5 - 0.2 * h ** 2.5
    g_value, g_err = guarded(values[:, None], np.array(EXPONENTS), 3.0, SAFETY)
    assert abs(g_value[0] - 1.0) < 1e-15 and g_err[0] < 1e-14


def test_the_estimate_holds_where_the_remainder_changes_sign():
    """A random STA loop (1/s, actuator mu = 0.045; seed 101 of studies/orbits/README.md's sweep), whose first level
    is resolved to 64 steps per half period: at rtol 1e-8 its levels 64 ... 512 gave a table estimate
    of 7.9e-10 for a power 1.85e-9 off, the remainder changing sign between the levels. The guarded
    estimate bounds every quantity."""
    loop = Loop.from_coefficients((1.0,), (1.0, 0.0), (1.0,), (0.002016980684560558, 0.08982161620813907, 1.0))
    ctrl = SuperTwisting(0.3559014174181824, 1.7768763054892087)
    fine = orbit(loop, ctrl, method="compiled", rtol=1e-11)
    o = orbit(loop, ctrl, method="compiled", rtol=1e-8)
    assert o.steps == 512 and max(o.error.values()) <= 1e-8
    true = {k: abs(getattr(o, k) / getattr(fine, k) - 1) for k in QTY}
    assert true["power"] > 1e-9  # the error the table's estimate missed is there
    for k in QTY:
        assert true[k] <= o.error[k] + fine.error[k], (k, true[k], o.error[k])


def test_a_fast_actuator_gets_a_first_level_that_resolves_it():
    """mu = 0.01 under a slow plant: at 16 steps per half period (T ~ 1.4 s) a step is ~4 actuator time
    constants and RK4 diverged from the balance (NewtonFailed, as the unlocked path did at 32). The first
    level is doubled until a step resolves 1/max|eig A| twice; the orbit is then shooting's."""
    from chatter_gym.orbits._compiled.orbit import resolved_steps

    mu = 0.01
    loop = Loop.from_coefficients([1.0], [1.0, 0.98, 0.91], [1.0], [mu * mu, 2 * mu, 1.0])
    ctrl = SuperTwisting(1.47, 1.81)
    p = _Packed(loop, ctrl)
    T = orbit(loop, ctrl, method="compiled", rtol=1e-6).period
    assert resolved_steps(p, T, LOCKED_STEPS, 1 << 15) >= 64
    assert resolved_steps(_Packed(*TABLE_II), 0.11, LOCKED_STEPS, 1 << 15) == LOCKED_STEPS  # resolved already
    o = orbit(loop, ctrl, method="compiled", rtol=1e-8)
    ref = orbit(loop, ctrl, rtol=1e-8)
    for k in QTY:
        assert abs(getattr(o, k) / getattr(ref, k) - 1) <= o.error[k] + ref.error[k], k


def test_compiled_agrees_with_shooting_on_random_sta_loops():
    """Twelve random loops (plant 1/(s^2 + a1 s + a0), actuator 1/(mu s + 1)^2, seed 7; studies/orbits/README.md):
    the compiled orbit converges on every one, and agrees with shooting's within the two estimates
    wherever shooting's simulation guess oscillates (all but one)."""
    rng = np.random.default_rng(7)
    compared = 0
    for _ in range(12):
        a1, a0, mu = rng.uniform(0.1, 3), rng.uniform(0.1, 3), 10 ** rng.uniform(-2.5, -0.5)
        ctrl = SuperTwisting(10 ** rng.uniform(-0.5, 1), 10 ** rng.uniform(-0.5, 1))
        loop = Loop.from_coefficients([1.0], [1.0, a1, a0], [1.0], [mu * mu, 2 * mu, 1.0])
        o = orbit(loop, ctrl, method="compiled", rtol=1e-8)
        assert o.stable and max(o.error.values()) <= 1e-8
        try:
            ref = orbit(loop, ctrl, rtol=1e-8)
        except NewtonFailed:  # its simulation from x0 = 1 does not oscillate
            continue
        compared += 1
        for k in QTY:
            assert abs(getattr(o, k) / getattr(ref, k) - 1) <= o.error[k] + ref.error[k], (a1, a0, mu, ctrl, k)
    assert compared == 11


def test_an_orbit_with_more_switches_than_the_lock_holds_is_solved_unlocked(monkeypatch):
    """The locked metrics run counts its events (up, down, up: 3 on every orbit measured). Where there
    are more, the other switches' places in their steps drift between levels and the series does not
    hold: the compiled path then solves the unlocked levels, with their grid-phase probe. (Forced here:
    no paper loop has such an orbit.)"""
    from chatter_gym.orbits._compiled import orbit as co
    from chatter_gym.orbits._compiled import orbit as lo
    from chatter_gym.orbits._compiled.shooting import SWITCHES

    def more_switches(*args):
        out = list(original(*args))
        out[0] = SWITCHES
        return tuple(out)

    original = lo.locked_levels
    monkeypatch.setattr(lo, "locked_levels", more_switches)
    loop, ctrl = TABLE_II
    o = orbit(loop, ctrl, method="compiled", rtol=1e-6)
    p = _Packed(loop, ctrl)
    a, w = max(co._starts(loop, ctrl, p))
    y = quasi_linear_state(p.r.A, p.r.Bu, p.r.C, a, w, p.has_v)
    ref = co._result(loop, ctrl, p, *co._solve(p, ctrl, y, 1, co.COMPILED_STEPS, 1e-6, 1 << 15))
    assert o.steps == ref.steps >= 256 and o.period == ref.period and o.error == ref.error


def test_the_estimate_counts_the_levels_newton_error():
    """A fast actuator (mu = 0.004; a random loop of seed 11's sweep) makes the first level 1024 steps per
    half period: the table's error there is ~1e-13, and what is left is each level's Newton error (below
    tol = 1e-2 rtol) through the table (its weights sum to 2.99). At rtol 1e-8 the orbit is 1.5e-10 off
    an rtol 1e-11 one, where the table alone claimed 4e-13: the estimate now bounds it."""
    a1, a0, mu = 0.5173976938276924, 1.4483368054793768, 0.003968672947013333
    loop = Loop.from_coefficients([1.0], [1.0, a1, a0], [1.0], [mu * mu, 2 * mu, 1.0])
    ctrl = SuperTwisting(5.044451465982367, 3.7840017256297327)
    fine = orbit(loop, ctrl, method="compiled", rtol=1e-11)
    o = orbit(loop, ctrl, method="compiled", rtol=1e-8)
    assert o.steps >= 4096 and max(o.error.values()) <= 1e-8
    true = {k: abs(getattr(o, k) / getattr(fine, k) - 1) for k in QTY}
    assert max(true.values()) > 1e-11  # the Newton error is there to bound
    for k in QTY:
        assert true[k] <= o.error[k] + fine.error[k], (k, true[k], o.error[k])
