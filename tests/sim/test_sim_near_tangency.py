"""Regression: a super-twisting decision of the drift path whose sigma grazes 0 (two zeros ~1e-4 s
apart at |sigma| ~ 1e-9, between grid points) returned garbage (sup|sigma| 45 for 2.7e-5, 2.3e5 rad/s)
when its grid steps were merged (record_every = 0, the env's call); and its located first zero, left on
the old mode's side, made zero-length events that counted as periods; see docs/simulation.md, "Real
sliding and Zeno steps"."""

import pytest

from chatter_gym import Disturbance, Loop, SuperTwisting
from chatter_gym.sim import LoopBatch

# the loop and state of ChatteringMeasured-v0, seed 0, mu = 3e-3, Omega = 0.5, at its first decision
# (after one drift step): STA k1 = 1.80, k2 = 0.557 on 1/(s (mu s + 1)^2), mu = 3.2e-3
MU = 0.003202117439826618
GAINS = (1.7984784109503797, 0.5567328849079796)
DISTURBANCE = (1.0484931604435688, 0.4827125474501744, 0.1112195850011462)
DT = 0.0008891645587115642
STATE = (-2.595757443605527e-07, -0.0002047228584853813, 2.2110732276512123e-06, -0.31292555829083063)
MARKS = (0.3884712519099494, 0.0524021882432148)
T0, DURATION, MEASURE_FROM = 0.4265167620632031, 0.4552522540603209, 0.17071959527262032


def _decision(record_every=0, divisor=1):
    batch = LoopBatch(Loop.second_order_actuator(MU), SuperTwisting(*GAINS), Disturbance(*DISTURBANCE), dt=DT / divisor)
    batch.X[0] = STATE
    batch.modes[0] = 1
    batch.marks[0] = MARKS
    batch.t[0] = T0
    m = batch.advance(DURATION, measure_from=MEASURE_FROM, record_every=record_every, first_harmonic=False)
    assert not m["diverged"][0]
    return m["amplitude"][0], m["frequency"][0]


@pytest.fixture(scope="module")
def reference():
    amp4, freq4 = _decision(divisor=4)
    amp8, freq8 = _decision(divisor=8)
    assert amp8 == pytest.approx(amp4, rel=1e-3) and freq8 == pytest.approx(freq4, rel=1e-3)
    assert amp4 == pytest.approx(2.667e-5, rel=1e-3) and freq4 == pytest.approx(229.3, rel=1e-3)
    return amp4, freq4


@pytest.mark.parametrize("record_every", [0, 1, 2, 7, 50])
def test_the_grazing_decision_is_no_garbage(reference, record_every):
    # 0, 7, 50 (grid steps merged next to the graze) gave sup|sigma| = 45-48 at 2.3e5 rad/s
    amp, freq = _decision(record_every=record_every)
    assert amp == pytest.approx(reference[0], rel=0.03)  # 0: +0.4 %, 1: +2.1 % (dt's own error here)


def test_the_grazing_decision_counts_no_zero_length_periods(reference):
    # the located first zero of the graze lies on the old mode's side (Newton's last residual), and the next
    # sub-step takes that as an event at tau = 0: with each flip to +1 an up marker that was 328.8 rad/s for
    # 229.3; a zero-length event now cancels the event before it, markers included (228.6)
    assert _decision(record_every=0)[1] == pytest.approx(reference[1], rel=0.03)
