"""The |sigma|^rho term for every rho, not only 1/2 and 1/3: convergence under step halving, and what a
record does to the trajectory.

Before the stretched sub-steps carried w = |sigma|^(1/m), rho = 0.4 (m = 5) and 0.6 (m = 5) did not
converge: halving the default step moved the steady amplitude of the paper-000 loop by a large factor
(the |sigma|^rho term was dropped, or amplified from a rounding-size sigma, next to each switch).
"""

import numpy as np
import pytest

from chatter_gym.params import Loop, SuperTwisting
from chatter_gym.sim import LoopBatch

LOOP = Loop.second_order_actuator(0.01)


def _controller(rho):
    return SuperTwisting(1.5 * 10 ** 0.5, 11.0, rho=rho)


def _final_states(rho, levels=5, t=0.5):
    """States after about t (whole default steps) from sigma(0) = 0.01 (about 10 switches) at the
    default step / 2^j."""
    dt0 = LoopBatch(LOOP, _controller(rho)).dt[0]
    out = []
    for j in range(levels):
        b = LoopBatch(LOOP, _controller(rho), x0=0.01, dt=dt0 / 2 ** j)
        b.advance(round(t / dt0) * dt0, measure_from=np.inf)
        out.append(b.X[0].copy())
    return np.array(out)


@pytest.mark.parametrize("rho", [0.4, 0.6])
def test_halving_the_step_converges_for_rho(rho):
    """Errors against the run at 1/16 of the default step shrink about 2x per halving: first order,
    since RK4 in the stretched variable t - t_e ~ theta^m does not integrate theta^(m-1) exactly for
    m = 5 (an O(H) error per switch, 7e-5 H |dx/dt| with m substeps). Measured (relative to the
    state): 1.1e-5, 5.6e-6, 3.9e-6, 1.0e-6 at rho = 0.4; 5.3e-6, 2.9e-6, 1.2e-6, 3.8e-7 at 0.6; the
    same errors against an independent solve_ivp integration (DOP853, rtol 1e-12, the switches
    as terminal events). Before the fix: 1e-2 to O(1)."""
    xs = _final_states(rho)
    scale = np.abs(xs[-1]).max()
    err = np.array([np.abs(x - xs[-1]).max() for x in xs[:-1]]) / scale
    assert err[0] < 3e-5, err
    assert err[0] / err[-1] > 5.0, err  # three halvings: order >= 0.8 on average
    assert np.all(np.diff(err) < 0), err


def test_record_blocks_merges_and_costs_accuracy():
    """A record point never lies inside a merged step (the driver records grid points only), so
    with ``record_every`` a switch closer than h/2 before a record point gets a plain RK4 step next
    to it: the trajectory is a different (less accurate) one, documented in docs/simulation.md.
    At rho = 0.4 after 0.5 s, record_every=1 moves the state by more than the step error of the run
    without a record (against the run at 1/16 of the step), which the assertions bound."""
    dt0 = LoopBatch(LOOP, _controller(0.4)).dt[0]
    T = round(0.5 / dt0) * dt0
    xs = {}
    for every, dt in ((0, dt0), (1, dt0), (0, dt0 / 16)):
        b = LoopBatch(LOOP, _controller(0.4), x0=0.01, dt=dt)
        b.advance(T, measure_from=np.inf, record_every=every)
        xs[every, dt] = b.X[0].copy()
    ref = xs[0, dt0 / 16]
    err_plain = np.abs(xs[0, dt0] - ref).max() / np.abs(ref).max()
    err_record = np.abs(xs[1, dt0] - ref).max() / np.abs(ref).max()
    assert err_plain < 3e-5
    assert 5 * err_plain < err_record < 1e-3, (err_plain, err_record)
