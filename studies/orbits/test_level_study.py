"""The phase-locked levels' error series (``python -m studies.orbits.level_study``): a series in
h^(3/2) and h^(5/2), and few levels against the compiled orbit."""

import math

import numpy as np
import pytest

from chatter_gym.orbits import orbit
from chatter_gym.orbits._compiled.extrapolation import richardson_table
from chatter_gym.orbits._compiled.phase_lock import EXPONENTS
from chatter_gym.params import Loop, SuperTwisting
from studies.orbits.level_study import few_levels, levels

STA_002 = (Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (0.01, 1.0)), SuperTwisting(0.6, 0.8))
TABLE_II = (Loop.second_order_actuator(0.01), SuperTwisting(1.5 * math.sqrt(10.0), 11.0))
TABLE_V = (Loop.second_order_actuator(0.1768), SuperTwisting(2.127 * math.sqrt(60.0), 66.0))
QTY = ("period", "amplitude", "power", "first_harmonic")


@pytest.mark.parametrize("loop, ctrl", [TABLE_II, TABLE_V, STA_002])
def test_locked_levels_error_is_a_series_in_h_to_the_three_halves_and_five_halves(loop, ctrl):
    """Differences of successive levels shrink by ~2^1.5 (order 3/2, approached from below by the h^2.5
    term: 2.2-2.9 from level 128 on; 1.7 on 002 at 64); with the h^1.5 and h^2.5 terms eliminated, by at least 10 (order
    ~4, measured 12-23), where the estimate assumes 2^3 - 1. (The column with h^1.5 alone eliminated is
    not tested: its differences change sign at the coarse levels, where b h^2.5 is not yet above c h^4.)"""
    rows = levels(loop, ctrl, 1024)  # levels 16 ... 1024: T, amplitude, power, first harmonic
    cols = richardson_table(rows, EXPONENTS)
    raw, last = (np.abs(np.diff(cols[k], axis=0)) for k in (0, 2))
    raw_ratio, last_ratio = raw[:-1] / raw[1:], last[:-1] / last[1:]
    assert np.all((raw_ratio[3:] > 2.2) & (raw_ratio[3:] < 3.2)), raw_ratio
    assert np.all(last_ratio > 10), last_ratio


def test_level_study_few_levels_is_the_compiled_orbit_and_three_levels_do_not_bound_1e6():
    """``level_study.few_levels`` (README.md, "The kernel steps alone stay under 10x"): stopped at
    128 steps per half period it is the compiled orbit at rtol 1e-6 (the same extrapolant, within its
    estimate), in more than a tenth of the benchmark simulation's 10000 kernel steps on Table II (so the
    steps alone are under 10x); stopped at 64 its estimate is above 1e-6."""
    loop, ctrl = TABLE_II
    o = orbit(loop, ctrl, method="compiled", rtol=1e-6)
    N, steps, est, value = few_levels(loop, ctrl, 128)
    assert N == o.steps == 128 and np.max(est) <= 1e-6
    for k, v in zip(QTY, value):
        assert abs(v / getattr(o, k) - 1) <= o.error[k]
    assert 1000 < steps < 2000
    N3, steps3, est3, _ = few_levels(loop, ctrl, 64)
    assert N3 == 64 and np.max(est3) > 1e-6 and steps3 < steps
