"""Fuzz suite over the orbits: ``orbit`` (every method) and ``forced_dynamics`` on random loops and
controllers. Contract: a finite orbit, or ``NewtonFailed`` / ``ValueError`` with a message; never
another exception or a hang (the guess from a simulation that switched at the step's own scale ran
200 windows twice, 32 s; a short forced run ended in numpy's zero-size reduction error)."""

import math

import pytest
from fuzz_strategies import FUZZ
from hypothesis import given
from hypothesis import strategies as st

from chatter_gym import Disturbance, FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from chatter_gym.orbits import NewtonFailed, forced_dynamics, orbit

GAIN = st.floats(0.05, 200.0)
VERDICTS = ("periodic (locked", "quasi-periodic", "chaotic", "undecided")


def _controller(kind, a, b):
    return {"sta": lambda: SuperTwisting(a, b), "fosmc": lambda: FirstOrderSMC(a),
            "pfsm": lambda: PowerFractional(a, 0.5 if b < 1.0 else 1.0 / 3.0),
            "hysteresis": lambda: FirstOrderSMC(a, hysteresis=1e-2 * min(a, b))}[kind]()


def _loop(a1, a0, mu):
    """1/(s^2 + a1 s + a0) under 1/(mu s + 1): a 3-state loop, whose kernel path the rest of the suite
    compiles too (4-state orbits: tests/orbits)."""
    return Loop.from_coefficients((1.0,), (1.0, a1, a0), (1.0,), (mu, 1.0))


@pytest.fixture(scope="module", autouse=True)
def compiled():
    """Every path the examples take, compiled once before the 30 s guard times them (from an empty
    cache the compiled orbits alone take ~48 s: docs/simulation.md, "Compilation"; the suite's orbit
    tests reuse what this compiles)."""
    for ctrl, methods in ((SuperTwisting(1.0, 1.0), ("compiled", "shooting")),
                          (PowerFractional(1.0, 1.0 / 3.0), ("compiled", "shooting")),
                          (FirstOrderSMC(1.0), ("compiled", "shooting", "exact"))):
        for method in methods:
            try:
                orbit(_loop(1.0, 1.0, 0.05), ctrl, method=method, rtol=1e-4)
            except (NewtonFailed, ValueError):
                pass
    forced_dynamics(Loop.second_order_actuator(0.05), SuperTwisting(5.0, 5.0), Disturbance(0.5, 5.0), iterations=4,
                    transient_periods=1, blocks=2)


@FUZZ
@given(kind=st.sampled_from(["sta", "fosmc", "pfsm", "hysteresis"]), a=GAIN, b=GAIN,
       method=st.sampled_from(["compiled", "shooting", "exact"]), a1=st.floats(0.05, 5.0), a0=st.floats(0.05, 5.0),
       mu=st.floats(1e-3, 1.0), rtol=st.sampled_from([1e-4, 1e-6]))
def test_orbit_answers_or_refuses(kind, a, b, method, a1, a0, mu, rtol, no_hang):
    no_hang()
    try:
        o = orbit(_loop(a1, a0, mu), _controller(kind, a, b), method=method, rtol=rtol)
    except (NewtonFailed, ValueError) as e:
        assert str(e)
        return
    assert math.isfinite(o.period) and o.period > 0
    assert math.isfinite(o.amplitude) and o.amplitude > 0 and math.isfinite(o.power)
    assert all(math.isfinite(abs(m)) for m in o.multipliers)


@FUZZ
@given(kind=st.sampled_from(["sta", "fosmc"]), a=st.floats(0.5, 50.0), b=st.floats(0.5, 50.0),
       mu=st.floats(1e-3, 0.3), Omega=st.floats(0.5, 100.0), iterations=st.integers(4, 60),
       transient=st.integers(1, 40), blocks=st.integers(1, 5))
def test_forced_dynamics_answers_or_refuses(kind, a, b, mu, Omega, iterations, transient, blocks, no_hang):
    no_hang()
    try:
        r = forced_dynamics(Loop.second_order_actuator(mu), _controller(kind, a, b), Disturbance(0.5, Omega),
                            iterations=iterations, transient_periods=transient, blocks=blocks)
    except (NewtonFailed, ValueError) as e:
        assert str(e)
        return
    assert r.verdict.startswith(VERDICTS), r.verdict
    assert r.lock_period is None or 1 <= r.lock_period <= len(r.section) // 2
