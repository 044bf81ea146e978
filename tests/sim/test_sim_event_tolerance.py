"""``LoopBatch.advance(event_rtol=...)``: the env's looser Newton on a switch's time moves the
metrics far less than RK4's own error at the env's step, and a bad tolerance is refused by name."""

import math

import numpy as np
import pytest

from chatter_gym import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from chatter_gym.envs.core import EVENT_RTOL
from chatter_gym.sim import LoopBatch
from chatter_gym.sim._kernel.layout import NEWTON_RTOL

PERIOD = 2 * math.pi / 50.0  # the paper loop at mu = 0.01 chatters near 50 rad/s under each of these
CONTROLLERS = [FirstOrderSMC(1.2), SuperTwisting(6.7, 11.0), PowerFractional(5.0, 1.0 / 3.0)]


def _metrics(ctrl, steps_per_period, event_rtol):
    b = LoopBatch(Loop.second_order_actuator(0.01), ctrl, Disturbance(), dt=PERIOD / steps_per_period)
    m = b.advance(30 * PERIOD, measure_from=10 * PERIOD, event_rtol=event_rtol)
    return np.array([m[k][0] for k in ("amplitude", "frequency", "power")])


@pytest.mark.parametrize("ctrl", CONTROLLERS, ids=["relay", "sta", "pfsm"])
def test_the_envs_event_tolerance_is_far_below_rk4s_error_at_the_envs_step(ctrl):
    """At 32 steps per period (the env's) the tolerance moves amplitude, frequency and power by less
    than 1 % of RK4's own error there (``python -m studies.kernel_convergence.event_tolerance``), so
    the env's metrics keep their accuracy; 1e-7 would not (the super-twisting loop's moves by ~2 %)."""
    ref = _metrics(ctrl, 2048, NEWTON_RTOL)
    strict, loose = _metrics(ctrl, 32, NEWTON_RTOL), _metrics(ctrl, 32, EVENT_RTOL)
    rk4 = np.abs(strict / ref - 1)
    tol = np.abs(loose / strict - 1)
    assert np.all(tol < 0.01 * np.maximum(rk4, 1e-7)), (tol, rk4)
    assert np.any(loose != strict)  # the tolerance reached the careful step


@pytest.mark.parametrize("bad", [0.0, -1e-7, 2e-3, float("nan"), "1e-7", None])
def test_a_bad_event_tolerance_is_refused_by_name(bad):
    b = LoopBatch(Loop.second_order_actuator(0.01), SuperTwisting(6.7, 11.0))
    with pytest.raises(ValueError, match=r"^event_rtol must be a number in \(0, 0.001\]"):
        b.advance(0.01, event_rtol=bad)
