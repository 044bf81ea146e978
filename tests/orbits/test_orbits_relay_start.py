"""The closed form's own start (orbits/_start.py) and its dense algebra (hb/dense.py):
the describing-function frequencies against harmonic_balance's, orbit(method="exact") without a
guess against the simulation's guess, with no kernel step, and its fallback."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from orbit_systems import fold_loop, h_multiple

from chatter_gym.hb import harmonic_balance, relay_orbits
from chatter_gym.orbits import _relay as relay_exact
from chatter_gym.orbits import orbit
from chatter_gym.hb.dense import matmul, matvec, solve
from chatter_gym.orbits._start import balance_frequencies
from chatter_gym.params import FirstOrderSMC, Loop
from chatter_gym.sim import LoopBatch

RELAY_002 = Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (1e-4, 0.01, 1.0))
CASES = [(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0, hysteresis=0.01)),
         (Loop.second_order_actuator(1e-3), FirstOrderSMC(2.0)),
         (RELAY_002, FirstOrderSMC(1.0)),
         (h_multiple(), FirstOrderSMC(1.0)),
         (fold_loop(), FirstOrderSMC(1.0, hysteresis=1.4448)),
         (fold_loop(), FirstOrderSMC(1.0, hysteresis=1.0))]


@pytest.mark.parametrize("loop, ctrl", CASES)
def test_balance_frequencies_are_harmonic_balances(loop, ctrl):
    got = balance_frequencies(loop.W, ctrl.M, ctrl.hysteresis)
    want = sorted(s.frequency for s in harmonic_balance(loop, ctrl).solutions)
    assert len(got) == len(want) >= 1
    np.testing.assert_allclose(got, want, rtol=1e-12)


def test_balance_frequencies_of_a_loop_without_balance_are_empty():
    # relative degree 1: the Nyquist plot never reaches the negative real axis
    assert balance_frequencies(Loop.from_coefficients([1.0], [1.0, 1.0]).W, 1.0, 0.0).size == 0


@pytest.fixture
def kernel_calls(monkeypatch):
    """How many times the simulation kernel runs (LoopBatch.advance) inside the test."""
    calls = []
    original = LoopBatch.advance

    def counted(self, *args, **kwargs):
        calls.append(1)
        return original(self, *args, **kwargs)

    monkeypatch.setattr(LoopBatch, "advance", counted)
    return calls


@pytest.mark.parametrize("loop, ctrl", CASES[:3] + CASES[4:5])
def test_exact_orbit_without_guess_runs_no_simulation_and_equals_the_simulated_start(loop, ctrl, kernel_calls):
    o = orbit(loop, ctrl, method="exact")
    assert not kernel_calls
    from_sim = orbit(loop, ctrl, method="exact", x0=3.0 if loop == fold_loop() else 1.0)
    assert kernel_calls  # the simulation's guess
    assert o.stable and from_sim.stable
    for q in ("period", "amplitude", "power", "first_harmonic"):
        assert getattr(o, q) == pytest.approx(getattr(from_sim, q), rel=1e-11), q
    np.testing.assert_allclose(o.state, from_sim.state, rtol=0, atol=1e-11 * np.abs(o.state).max())


def test_exact_orbit_without_guess_is_the_stable_orbit_of_largest_amplitude():
    # H_multiple: three symmetric orbits, HB's Loeb test calls two stable, only w = 0.444 is
    loop = h_multiple()
    exact = relay_orbits(loop, 1.0).solutions
    o = orbit(loop, FirstOrderSMC(1.0), method="exact")
    best = max((s for s in exact if s.stable), key=lambda s: s.amplitude)
    assert o.frequency == pytest.approx(best.frequency, rel=1e-12)
    assert o.amplitude == pytest.approx(best.amplitude, rel=1e-12) and o.stable


def test_exact_orbit_without_a_stable_start_falls_back_to_the_simulation(monkeypatch, kernel_calls):
    loop, ctrl = Loop.second_order_actuator(0.1), FirstOrderSMC(1.0, hysteresis=0.01)
    direct = orbit(loop, ctrl, method="exact")
    none = relay_exact._stable_from_balance(np.array([1.0]), np.array([1.0, 1.0]), np.zeros((1, 1)), np.ones(1),
                                            np.ones(1), 1.0, 0.0, 50, 64)  # 1/(s+1): no balance at all
    assert none[0] == 3
    monkeypatch.setattr(relay_exact, "_stable_from_balance", lambda *args: none)
    assert relay_exact.stable_relay_orbit(loop, ctrl) is None
    fallback = orbit(loop, ctrl, method="exact")
    assert kernel_calls and fallback.period == pytest.approx(direct.period, rel=1e-12)


def test_exact_orbit_records_its_trajectory_only_when_read(kernel_calls):
    o = orbit(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0), method="exact")
    assert not kernel_calls
    rec = o.trajectory
    assert len(kernel_calls) == 1 and rec["t"][-1] == pytest.approx(o.period, rel=1e-12)


def test_exact_newton_stops_at_rounding_beside_a_fold():
    """At 3e-6 from the fold the half-period condition has a near-double root: Newton's steps stall at
    ~1e-12 of h. It stops there, at the point of least residual, well before its 50 iterations."""
    ctrl = FirstOrderSMC(1.0, hysteresis=1.4448134537)
    o = orbit(fold_loop(), ctrl, method="exact", x0=3.0)
    assert o.newton_iterations < 50 and max(o.error.values()) < 1e-10
    shot = orbit(fold_loop(), ctrl, x0=3.0)
    assert o.period == pytest.approx(shot.period, rel=1e-9)


matrices = st.integers(1, 9).flatmap(lambda n: st.tuples(
    st.lists(st.floats(-10, 10), min_size=n * n, max_size=n * n), st.lists(st.floats(-10, 10), min_size=n,
                                                                              max_size=n)))


@settings(max_examples=60, deadline=None)
@given(matrices)
def test_dense_algebra_equals_numpy(data):
    flat, vec = data
    n = len(vec)
    K = np.array(flat).reshape(n, n) + 25 * np.eye(n)  # diagonally dominant: well conditioned
    y = np.array(vec)
    np.testing.assert_allclose(matmul(K, K), K @ K, rtol=1e-13, atol=1e-12)
    np.testing.assert_allclose(matvec(K, y), K @ y, rtol=1e-13, atol=1e-12)
    R = np.stack([y, 2 * y + 1], axis=1)
    np.testing.assert_allclose(solve(K, R), np.linalg.solve(K, R), rtol=1e-10, atol=1e-13)


def test_dense_solve_pivots():
    K = np.array([[0.0, 1.0, 2.0], [1.0, 0.0, 3.0], [4.0, -3.0, 8.0]])  # a zero pivot without row swaps
    R = np.array([[1.0], [2.0], [3.0]])
    np.testing.assert_allclose(solve(K, R), np.linalg.solve(K, R), rtol=1e-13)
    assert not np.all(np.isfinite(solve(np.zeros((2, 2)), np.ones((2, 1)))))
    assert math.isfinite(float(solve(np.eye(1), np.ones((1, 1)))[0, 0]))


def test_floquet_check_of_a_relay_uses_the_closed_form(kernel_calls):
    """harmonic_balance_floquet on H_multiple under the ideal relay: every HB solution is matched with
    the exact relay orbit by the closed form (no kernel call), its stability that of relay_orbits."""
    from chatter_gym.hb import IdealRelay
    from chatter_gym.orbits import harmonic_balance_floquet

    loop = h_multiple()
    res = harmonic_balance_floquet(loop, IdealRelay(1.0))
    assert not kernel_calls
    exact = relay_orbits(loop, 1.0).solutions
    assert len(res.solutions) == 3
    for s in res.solutions:
        info = s.extra["floquet"]
        assert info["found"], info
        (e,) = [x for x in exact if abs(x.frequency / info["frequency"] - 1) < 1e-9]
        assert s.stable == e.stable and info["amplitude"] == pytest.approx(e.amplitude, rel=1e-12)
        assert info["spectral_radius"] == pytest.approx(e.stability_index ** 2, rel=1e-9)  # half-period rho, squared
    assert {s.stable for s in res.solutions} == {True, False}


@st.composite
def relay_loops(draw):
    """Random strictly proper loops (real and complex poles over five decades, an integrator or not,
    zeros) under an ideal relay or one with hysteresis."""
    from chatter_gym.params import TransferFunction

    den = [1.0]
    for _ in range(draw(st.integers(1, 3))):
        if draw(st.booleans()):
            den = np.polymul(den, [1.0, 10 ** draw(st.floats(-2, 3))])
        else:
            wn, zeta = 10 ** draw(st.floats(-2, 3)), draw(st.floats(0.05, 1.5))
            den = np.polymul(den, [1.0, 2 * zeta * wn, wn * wn])
    if draw(st.booleans()):
        den = np.polymul(den, [1.0, 0.0])
    num = [10 ** draw(st.floats(-2, 4))]
    for _ in range(draw(st.integers(0, max(0, len(den) - 3)))):
        num = np.polymul(num, [1.0, 10 ** draw(st.floats(-2, 3))])
    W = TransferFunction(tuple(num), tuple(den))
    M = 10 ** draw(st.floats(-1, 1))
    b = draw(st.sampled_from([0.0, 0.01, 0.1])) * M * abs(complex(W(1j * 10.0)))
    return W, FirstOrderSMC(M, hysteresis=b)


@settings(max_examples=80, deadline=None)
@given(relay_loops())
def test_balance_frequencies_are_every_harmonic_balance(case):
    """Every frequency harmonic_balance finds (polished, |NW + 1| < 1e-9) is a start, and every start
    is a balance: Im W + pi b/(4M) = 0 with Re W < 0."""
    W, ctrl = case
    got = balance_frequencies(W, ctrl.M, ctrl.hysteresis)
    for s in harmonic_balance(W, ctrl).solutions:
        assert any(abs(w / s.frequency - 1) < 1e-7 for w in got), (s.frequency, got)
    c = np.pi * ctrl.hysteresis / (4 * ctrl.M)
    for w in got:
        Wj = complex(W(1j * w))
        assert Wj.real < 0 and abs(Wj.imag + c) <= 1e-7 * (abs(Wj) + c), (w, Wj)
