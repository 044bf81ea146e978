"""Accuracy by convergence: halving the default step moves the metrics by < 1e-4 on every
simulated table case of paper 000, and the event handling is 4th order for the relay."""

import copy

import numpy as np
import pytest
from paper_cases import table_cases

from chatter_gym.params import Disturbance, FirstOrderSMC, Loop, SuperTwisting
from chatter_gym.sim import LoopBatch, chattering_period_estimate, simulate_batch, window_length

CASES = table_cases()


@pytest.fixture(scope="module")
def halving_runs():
    """Warm start (transient discarded by the automatic criterion at the default step), then the
    same span at the default step and at half of it, from the same state: 2 windows (>= 40
    periods) without disturbance. With the disturbance, several table cases are chaotic: a 1e-15
    change of the state grows to 10% within a few dozen chattering periods (see
    test_disturbed_sta_is_chaotic), so a pointwise comparison over long horizons tests the
    dynamics, not the integrator; there the span is 8 predicted chattering periods."""
    labels, loops, ctrls, dists = zip(*CASES)
    W = np.array([window_length(lp, d) for lp, d in zip(loops, dists)])
    Tc = np.array([chattering_period_estimate(lp) for lp in loops])
    warm = simulate_batch(loops, ctrls, dists)
    batch = LoopBatch(loops, ctrls, dists)
    batch.advance(np.array([r.t_final for r in warm]), measure_from=np.inf)
    fine = copy.deepcopy(batch)
    fine.dt = batch.dt / 2
    span = np.where([d.alpha > 0 for d in dists], 8 * Tc, 2 * W)
    span = np.rint(span / batch.dt) * batch.dt  # whole coarse steps: the same window for both
    return labels, batch.advance(span), fine.advance(span)


@pytest.mark.parametrize("key", ["amplitude", "frequency", "power"])
def test_halving_the_step_changes_metrics_by_less_than_1e_4(halving_runs, key):
    labels, coarse, fine = halving_runs
    worst = []
    for i, lab in enumerate(labels):
        x, y = coarse[key][i], fine[key][i]
        assert x > 0 and y > 0, lab
        worst.append((abs(x - y) / abs(y), lab))
    rel, lab = max(worst)
    assert rel < 1e-4, f"{key} moved by {rel:.2e} at {lab}"


def _final_state(ctrl, dt, t=0.5):
    b = LoopBatch(Loop.second_order_actuator(0.01), ctrl, Disturbance(1.0, 10.0), x0=0.01, dt=dt)
    b.advance(t, measure_from=np.inf)
    return b.X[0].copy()


def test_relay_switching_is_fourth_order():
    """With the switching instants located inside the step, RK4 keeps its order across switches:
    the error ratio for halved steps is ~16 (a scheme evaluating sign() in the stages gives ~2)."""
    ctrl = FirstOrderSMC(66.0)
    xs = [_final_state(ctrl, 1e-3 / 2 ** j) for j in range(4)]
    d = [np.abs(xs[j] - xs[j + 1]).max() for j in range(3)]
    orders = np.log2(np.array(d[:-1]) / np.array(d[1:]))
    assert np.all(orders > 3.7), orders


def test_super_twisting_converges_faster_than_first_order():
    """|sigma|^(1/2) is not smooth at a switch; the stretched sub-steps keep the error far below a
    first-order scheme's: errors shrink at least 2x per halving and are small in absolute terms."""
    ctrl = SuperTwisting(4.74, 11.0)
    xs = [_final_state(ctrl, 1e-3 / 2 ** j) for j in range(4)]
    d = np.array([np.abs(xs[j] - xs[j + 1]).max() for j in range(3)])
    assert d[-1] < d[0] / 4
    assert d[0] < 1e-5 * np.abs(xs[-1]).max()


def test_disturbed_sta_is_chaotic():
    """Why the disturbed cases are compared over a short span: at a *fixed* step, a 1e-13 change of
    the plant state grows to an O(1) difference in sigma within one disturbance period (while the
    step comparison over 8 chattering periods agrees to < 1e-4). (A 1e-15 change, a few ulps, can
    be rounded away where the motion contracts: from this state it was, for one kernel's last digits.)"""
    lp, d, c = Loop.second_order_actuator(0.001), Disturbance(1.0, 1.0), SuperTwisting(1.5, 1.1)
    batch = LoopBatch(lp, c, d)
    batch.advance(3 * window_length(lp, d), measure_from=np.inf)
    other = copy.deepcopy(batch)
    other.X[0, :-1] *= 1.0 + 1e-13
    a = batch.advance(window_length(lp, d), record_every=8)["record"][0]
    b = other.advance(window_length(lp, d), record_every=8)["record"][0]
    ok = np.isfinite(a[:, 1])
    gap = np.abs(a[ok, 1] - b[ok, 1]).max() / np.abs(a[ok, 1]).max()
    assert gap > 0.1
