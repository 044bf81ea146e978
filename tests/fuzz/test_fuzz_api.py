"""Fuzz suite over the Python API: ``Loop``/``TransferFunction``, the controllers, ``Disturbance``,
``harmonic_balance``, ``design_sta`` and ``simulate``. Contract: a correct result (finite where the
result is defined, flags where it is not) or a ValueError; never another exception or a hang."""

import math

import numpy as np
from fuzz_strategies import COEFFS, FUZZ, NUMBERS
from hypothesis import given
from hypothesis import strategies as st

from chatter_gym import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting, simulate
from chatter_gym.hb import design_sta, harmonic_balance

ANY = st.one_of(NUMBERS, st.sampled_from(["1", "x", None, [1.0], (1, 2), {}, 1 + 2j, True]))


def _controller(kind, a, b, c):
    if kind == "fosmc":
        return FirstOrderSMC(a, hysteresis=abs(b) if isinstance(b, float) and b == b else 0.0)
    if kind == "pfsm":
        return PowerFractional(a, c)
    return SuperTwisting(a, b, c)


@FUZZ
@given(kind=st.sampled_from(["sta", "fosmc", "pfsm"]), a=ANY, b=ANY, c=st.one_of(st.just(0.5), ANY))
def test_controllers_validate_or_build(kind, a, b, c):
    try:
        ctrl = _controller(kind, a, b, c)
    except ValueError:
        return
    for v in vars(ctrl).values():
        assert isinstance(v, float) and math.isfinite(v)


@FUZZ
@given(num=st.one_of(COEFFS, ANY), den=st.one_of(COEFFS, ANY), act=st.one_of(COEFFS, st.just([1.0])))
def test_loops_validate_or_build(num, den, act):
    try:
        loop = Loop.from_coefficients(num, den, [1.0], act)
    except ValueError:
        return
    assert loop.W.strictly_proper and all(math.isfinite(c) for c in loop.W.num + loop.W.den)


@FUZZ
@given(den=st.sampled_from([[1, 0], [1, 1, 0], [1, 2, 1, 0], [0.01, 1, 0], [1, 1e-20, 0], [1, -1, 0], [1, 0, 0]]),
       kind=st.sampled_from(["sta", "fosmc", "pfsm"]), a=NUMBERS, b=NUMBERS,
       constant=st.sampled_from(["exact", "paper", "bogus"]))
def test_harmonic_balance_answers_or_refuses(den, kind, a, b, constant, no_hang):
    no_hang()
    try:
        res = harmonic_balance(([1.0], den), _controller(kind, a, b, 0.5), constant=constant)
    except ValueError:
        return
    for s in res.solutions:
        assert s.amplitude > 0 and s.frequency > 0 and math.isfinite(s.amplitude) and math.isfinite(s.frequency)
        W = np.polyval([1.0], 1j * s.frequency) / np.polyval(den, 1j * s.frequency)
        assert np.isfinite(W)
    assert res.solutions or res.reason


@FUZZ
@given(Delta=NUMBERS, mu=st.one_of(st.none(), NUMBERS), objective=st.sampled_from(["amplitude", "power", "x"]),
       k2f=NUMBERS, rnd=st.one_of(st.none(), st.integers(-3, 20), NUMBERS))
def test_design_answers_or_refuses(Delta, mu, objective, k2f, rnd):
    try:
        d = design_sta(Delta, mu, objective, k2_factor=k2f, round_coefficient=rnd)
    except ValueError:
        return
    assert d.k1 > 0 and d.k2 > 0 and math.isfinite(d.k1) and math.isfinite(d.k2)
    if d.amplitude is not None:
        assert math.isfinite(d.amplitude) and math.isfinite(d.power) and d.amplitude > 0


@FUZZ
@given(mu=NUMBERS, kind=st.sampled_from(["sta", "fosmc"]), gain=NUMBERS, alpha=NUMBERS, Omega=NUMBERS,
       dt=st.one_of(st.none(), NUMBERS), t_final=st.one_of(st.none(), NUMBERS), x0=NUMBERS)
def test_simulate_answers_or_refuses(mu, kind, gain, alpha, Omega, dt, t_final, x0, no_hang, cheap_budget):
    no_hang()
    try:
        loop = Loop.second_order_actuator(mu)
        ctrl = SuperTwisting(gain, 1.1 * abs(gain)) if kind == "sta" else FirstOrderSMC(gain)
        r = simulate(loop, ctrl, Disturbance(alpha, Omega), x0=x0, dt=dt, t_final=t_final)
    except ValueError:
        return
    assert r.dt > 0 and r.window > 0 and isinstance(r.resolved, bool)
    if r.diverged:  # flagged: it may end in the very first step (t = 0)
        assert r.t_final >= 0
    else:
        assert r.t_final > 0 and math.isfinite(r.amplitude) and math.isfinite(r.power)
