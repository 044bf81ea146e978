"""Largest Lyapunov exponents: Lorenz's published value, a linear forced loop, a locked forced loop."""

import math

import numpy as np
import pytest

from chatter_gym.orbits._forced import StroboscopicMap, forced_dynamics, settled_state
from chatter_gym.orbits._forced import LORENZ_EXPONENT, largest_lyapunov, lorenz_map
from chatter_gym.params import Disturbance, FirstOrderSMC, Loop, SuperTwisting


def test_lorenz_exponent_within_its_error_bar():
    est = largest_lyapunov(lorenz_map(0.5, 0.005), [1.0, 1.0, 20.0], 0.5, 2000, transient=100, blocks=20)
    assert est.error < 0.02
    assert abs(est.exponent - LORENZ_EXPONENT) < 3 * est.error


def test_linear_forced_loop_exponent_is_the_closed_loop_decay_rate():
    """Inside the boundary layer the loop is linear: the exponent is max Re of the closed-loop poles,
    s (mu s + 1)^2 + M/eps = 0 (a closed form for the estimator on the kernel's stroboscopic map)."""
    mu, M, eps = 0.1, 1.1, 1.0
    loop, ctrl, dist = Loop.second_order_actuator(mu), FirstOrderSMC(M, boundary_layer=eps), Disturbance(0.1, 1.0)
    exact = float(np.max(np.roots([mu * mu, 2 * mu, 1.0, M / eps]).real))
    x = settled_state(loop, ctrl, dist, 400, 20)
    smap = StroboscopicMap(loop, ctrl, dist, 400)
    w = np.append(np.ones(smap.flow.d), 0.0)
    # transient: the first map only aligns the random initial separation with the slowest mode
    est = largest_lyapunov(smap, x, smap.tau, 20, d0=1e-5, weights=w, blocks=4, transient=2)
    assert est.exponent == pytest.approx(exact, rel=1e-6)


def test_locked_forced_response_has_a_negative_exponent():
    """000 Table IV STA at mu* = 0.125/Omega, Omega = 1: a response locked to the disturbance."""
    r = forced_dynamics(Loop.second_order_actuator(0.125), SuperTwisting(2.127, 1.1), Disturbance(1.0, 1.0),
                        iterations=60, transient_periods=100, blocks=6)
    for _, est in r.runs:
        assert est.exponent + 3 * est.error < 0
    assert r.lock_period == 1 and r.verdict.startswith("periodic")
    assert math.isfinite(r.exponent)


def _logistic(r, n=1000, x=0.3):
    out = []
    for i in range(n + 500):
        x = r * x * (1 - x)
        if i >= 500:
            out.append(x)
    return np.array(out)


def test_zero_one_test_tells_chaos_from_periodicity():
    from chatter_gym.orbits._forced import zero_one_test

    assert zero_one_test(_logistic(4.0)) > 0.95       # chaotic
    assert abs(zero_one_test(_logistic(3.5))) < 0.1   # period 4
    assert abs(zero_one_test(_logistic(3.83))) < 0.1  # period 3 window
    assert zero_one_test(np.full(200, 0.7)) == 0.0


def test_a_short_section_gets_a_lock_period_or_none():
    """A section shorter than the default search (tail 128 + 64 periods): periods up to half its
    length, each tried on at least as many points (a run of 40 iterations ended in numpy's zero-size
    reduction error here)."""
    from chatter_gym.orbits._forced import lock_period

    assert lock_period(np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]] * 10)) == 3
    assert lock_period(np.random.default_rng(0).random((40, 3))) is None
    assert lock_period(np.zeros((1, 3))) is None and lock_period(np.zeros((0, 3))) is None
    r = forced_dynamics(Loop.second_order_actuator(0.01), SuperTwisting(5.0, 5.0), Disturbance(0.5, 5.0),
                        iterations=40, transient_periods=20, blocks=4)
    assert r.verdict in ("periodic (locked; period not resolved yet)", "quasi-periodic", "chaotic", "undecided") \
        or r.verdict.startswith("periodic (locked, period")
