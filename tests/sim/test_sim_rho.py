"""The |sigma|^rho term for every rho, not only 1/2 and 1/3: convergence under step halving and a
trajectory that a record does not change.

Before the stretched sub-steps carried w = |sigma|^(1/m), rho = 0.4 (m = 5) and 0.6 (m = 5) did not
converge: halving the default step moved the steady amplitude of the paper-000 loop by up to 12x
(the |sigma|^rho term was dropped, or amplified from a rounding-size sigma, next to each switch).
"""

import numpy as np
import pytest

from chatter_gym.params import Loop, SuperTwisting
from chatter_gym.sim import LoopBatch

LOOP = Loop.second_order_actuator(0.01)


def _controller(rho):
    return SuperTwisting(1.5 * 10 ** 0.5, 11.0, rho=rho)


def _final_states(rho, levels=4, t=0.5):
    """States after t from sigma(0) = 0.01 (about 20 switches) at the default step / 2^j."""
    dt0 = LoopBatch(LOOP, _controller(rho)).dt[0]
    out = []
    for j in range(levels):
        b = LoopBatch(LOOP, _controller(rho), x0=0.01, dt=dt0 / 2 ** j)
        b.advance(t, measure_from=np.inf)
        out.append(b.X[0].copy())
    return np.array(out)


@pytest.mark.parametrize("rho", [0.4, 0.6])
def test_halving_the_step_converges_for_rho(rho):
    """Differences of successive halvings shrink at the order of the plain steps next to a switch
    (1 + rho: |sigma|^rho has unbounded derivatives there), and are small in absolute terms."""
    xs = _final_states(rho)
    scale = np.abs(xs[-1]).max()
    d = np.array([np.abs(xs[j] - xs[j + 1]).max() for j in range(len(xs) - 1)]) / scale
    orders = np.log2(d[:-1] / d[1:])
    assert np.all(orders > 1.0), (d, orders)
    assert d[0] < 1e-6, d


@pytest.mark.parametrize("rho", [0.4, 0.5])
def test_record_does_not_change_the_trajectory(rho):
    """Record samples that fall on a grid point skipped by a merged step are interpolated inside it,
    so recording every step gives the same bits as no record (no disturbance: nothing else differs)."""
    runs = []
    for every in (0, 1, 3):
        b = LoopBatch(LOOP, _controller(rho), x0=0.01)
        out = b.advance(0.5, measure_from=0.25, record_every=every)
        runs.append((b.X[0].copy(), out))
    for X, out in runs[1:]:
        np.testing.assert_array_equal(X, runs[0][0])
        for key in ("amplitude", "frequency", "power"):
            assert out[key][0] == runs[0][1][key][0], key
    rec = runs[1][1]["record"][0]
    t, sig = rec[:, 0], rec[:, 1]
    ok = np.isfinite(t)
    assert np.all(np.diff(t[ok]) > 0)
    # the interpolated samples lie on the curve: sigma is continuous at the resolution of the record
    assert np.abs(np.diff(sig[ok])).max() < 0.05 * np.abs(sig[ok]).max()
