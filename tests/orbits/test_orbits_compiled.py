"""Shooting in one numba call (orbit(method="compiled")): its start (the STA balance in numba) against
harmonic_balance, its orbits against shooting and long simulation, its error estimate against the
levels' measured convergence order, and its refusals."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from orbit_systems import table_cases

from chatter_gym.hb import harmonic_balance, power_constant
from chatter_gym.orbits import NewtonFailed, orbit
from chatter_gym.orbits._compiled import orbit as co
from chatter_gym.orbits._compiled.floquet import eigvals_across
from chatter_gym.orbits._compiled.quantities import level_quantities
from chatter_gym.orbits._start import sta_balance
from chatter_gym.params import FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from chatter_gym.sim import LoopBatch, simulate, step_size
from chatter_gym.sim._kernel.layout import METRIC_COLUMNS
from chatter_gym.sim.metrics import chattering_metrics

STA_002 = (Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (0.01, 1.0)), SuperTwisting(0.6, 0.8))
TABLE_II = (Loop.second_order_actuator(0.01), SuperTwisting(1.5 * math.sqrt(10.0), 11.0))
STA_CASES = [TABLE_II, (Loop.second_order_actuator(0.1768), SuperTwisting(2.127 * math.sqrt(60.0), 66.0)), STA_002,
             (Loop.from_coefficients([1.0], [1.0, 2.4, 2.8, 2.4, 1.0]), SuperTwisting(1.0, 0.5))]
QTY = ("period", "amplitude", "power", "first_harmonic")


def _balance(loop, ctrl):
    W = loop.W
    return sta_balance(np.asarray(W.num, float), np.asarray(W.den, float), ctrl.k1, ctrl.k2, power_constant(0.5))


@pytest.mark.parametrize("loop, ctrl", STA_CASES)
def test_sta_balance_is_harmonic_balance(loop, ctrl):
    w, a = _balance(loop, ctrl)
    hb = sorted(harmonic_balance(loop, ctrl).solutions, key=lambda s: s.frequency)
    assert len(w) == len(hb) >= 1
    np.testing.assert_allclose(w, [s.frequency for s in hb], rtol=1e-10)
    np.testing.assert_allclose(a, [s.amplitude for s in hb], rtol=1e-10)


@settings(max_examples=40, deadline=None)
@given(st.floats(0.05, 5.0), st.floats(0.05, 5.0), st.floats(1e-3, 0.5), st.floats(0.1, 10.0), st.floats(0.1, 10.0))
def test_sta_balance_agrees_with_harmonic_balance_on_random_loops(a1, a0, mu, k1, k2):
    """Plant 1/(s^2 + a1 s + a0), actuator 1/(mu s + 1)^2: every HB solution is a start and every start
    is an HB solution."""
    loop = Loop.from_coefficients([1.0], [1.0, a1, a0], [1.0], [mu * mu, 2 * mu, 1.0])
    ctrl = SuperTwisting(k1, k2)
    w, _ = _balance(loop, ctrl)
    hb = sorted(s.frequency for s in harmonic_balance(loop, ctrl).solutions)
    assert len(w) == len(hb)
    np.testing.assert_allclose(w, hb, rtol=1e-8)


@pytest.mark.parametrize("loop, ctrl", STA_CASES[:3])
def test_compiled_orbit_equals_shooting(loop, ctrl):
    """The same orbit as shooting's at the default rtol 1e-10: the locked levels reach it (an estimate
    below 1e-10), shooting stops at max_steps with an estimate of 6e-10 to 1.4e-9 (1.4e-9 on 002's
    loop, where it is 5e-11 off), and they agree within the sum of the two and to 1e-9, the orbits'
    goal."""
    ref = orbit(loop, ctrl)
    o = orbit(loop, ctrl, method="compiled")
    assert max(o.error.values()) <= 1e-10 and max(ref.error.values()) < 2e-9
    for k in QTY:
        assert abs(getattr(o, k) / getattr(ref, k) - 1) <= min(o.error[k] + ref.error[k], 1e-9), k
    assert o.symmetric and o.stable == ref.stable
    # multipliers from a forward-difference Jacobian at the first locked level (shooting's: central at
    # the finest, ~1e-5)
    np.testing.assert_allclose(np.abs(o.multipliers), np.abs(ref.multipliers), atol=1e-4)
    # the section state is the orbit's state on sigma = 0 (rising): the same point as shooting's
    scale = np.max(np.abs(ref.section_state))
    np.testing.assert_allclose(o.section_state, ref.section_state, atol=1e-6 * scale)
    assert 0 < o.section_time < o.period


@pytest.mark.parametrize("label", ["II/III k1=1.5sqrt(10)", "II/III k1=2.127sqrt(10)", "V sta mu=0.1768"])
def test_compiled_orbit_equals_long_simulation(label):
    _, loop, ctrl, _ = next(c for c in table_cases() if c[0] == label)
    o = orbit(loop, ctrl, method="compiled", rtol=1e-9)
    s = simulate(loop, ctrl, dt=step_size(loop) / 4, rtol=1e-9, max_windows=60)
    assert 2 * math.pi / s.frequency == pytest.approx(o.period, rel=1e-6)
    for k in ("amplitude", "power", "first_harmonic"):
        assert getattr(s, k) == pytest.approx(getattr(o, k), rel=1e-6), k


def test_compiled_orbit_runs_no_simulation(monkeypatch):
    monkeypatch.setattr(LoopBatch, "advance", lambda *a, **k: pytest.fail("the compiled path ran LoopBatch"))
    o = orbit(*TABLE_II, method="compiled", rtol=1e-6)
    assert o.stable and max(o.error.values()) <= 1e-6


def _unlocked(loop, ctrl, N):
    """The compiled path's unlocked levels N, 2N (what it runs for controllers it does not lock) from the
    balance of largest amplitude."""
    p = co._Packed(loop, ctrl)
    a, w = max(co._starts(loop, ctrl, p))
    y = co.quasi_linear_state(p.r.A, p.r.Bu, p.r.C, a, w, p.has_v)
    return co._result(loop, ctrl, p, *co._solve(p, ctrl, y, 1, N, 1e-15, 2 * N))


def test_levels_converge_at_order_about_two_and_a_half_so_the_estimate_divides_by_three():
    """Successive unlocked level differences of 002's STA orbit (each level solved from about the same
    mid-arc point; the compiled path locks the grid phase for STA, test_orbits_locked) shrink ~5.5 times
    per halving (order ~2.5), not 16: 1/15 of a difference would understate the error ~3.5 times; 1/3
    bounds it."""
    loop, ctrl = STA_002
    q = {N: _unlocked(loop, ctrl, N) for N in (32, 64, 128, 256)}
    fine = orbit(loop, ctrl, method="compiled", rtol=1e-11)
    for k in ("period", "amplitude"):
        v = [getattr(q[N], k) for N in sorted(q)]  # each at 2N (its finer level)
        d = np.abs(np.diff([getattr(q[32], k)] + v))[1:]
        ratios = d[:-1] / d[1:]
        assert np.all((ratios > 4) & (ratios < 8)), (k, ratios)
        for N in (64, 128, 256):  # the reported error bounds the true one
            true = abs(getattr(q[N], k) / getattr(fine, k) - 1)
            assert true <= q[N].error[k], (k, N, true, q[N].error[k])


def test_level_quantities_are_chattering_metrics():
    loop, ctrl = TABLE_II
    b = LoopBatch(loop, ctrl, dt=step_size(loop))
    b.advance(0.5, measure_from=np.inf, metrics=False)
    captured = {}
    import chatter_gym.sim.batch as batch

    original = batch.chattering_metrics

    def keep(raw):
        captured.update(raw)
        return original(raw)

    batch.chattering_metrics = keep
    try:
        m = b.advance(0.5)
    finally:
        batch.chattering_metrics = original
    met = np.array([captured[c][0] for c in METRIC_COLUMNS])
    q = level_quantities(met)
    ref = chattering_metrics({c: np.array([met[i]]) for i, c in enumerate(METRIC_COLUMNS)})
    assert q["amplitude"] == m["amplitude"][0] == ref["amplitude"][0]
    assert q["power"] == ref["power"][0] and q["first_harmonic"] == ref["first_harmonic"][0]
    assert 2 * math.pi / q["period"] == pytest.approx(ref["frequency"][0], rel=1e-15)


@settings(max_examples=50, deadline=None)
@given(st.integers(2, 6), st.integers(0, 2 ** 31 - 1))
def test_eigvals_across_equal_those_of_an_svd_basis(d, seed):
    rng = np.random.default_rng(seed)
    D, f = rng.normal(size=(d, d)), rng.normal(size=d)
    Q = np.linalg.svd(np.eye(d) - np.outer(f, f) / (f @ f))[0][:, :d - 1]
    want = np.linalg.eigvals(Q.T @ D @ Q)
    got = eigvals_across(D, f)
    assert got.shape == want.shape
    for x in want:  # the same multiset (a conjugate pair's order depends on rounding)
        assert np.min(np.abs(got - x)) <= 1e-10 * (1 + np.abs(want).max())


def test_compiled_takes_other_controllers_from_harmonic_balance_starts():
    loop = Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (1e-4, 0.01, 1.0))
    for ctrl in (PowerFractional(1.0, 1.0 / 3.0), FirstOrderSMC(1.0, hysteresis=0.01)):
        ref = orbit(loop, ctrl, rtol=1e-8)
        o = orbit(loop, ctrl, method="compiled", rtol=1e-8)
        assert o.period == pytest.approx(ref.period, rel=1e-7) and o.amplitude == pytest.approx(ref.amplitude, rel=1e-7)


def test_compiled_refuses_what_it_does_not_solve():
    loop, ctrl = TABLE_II
    with pytest.raises(ValueError, match="symmetric"):
        orbit(loop, ctrl, method="compiled", symmetric=False)
    with pytest.raises(ValueError, match="boundary layer"):
        orbit(loop, FirstOrderSMC(1.0, boundary_layer=0.01), method="compiled")
    with pytest.raises(ValueError, match="steps"):
        orbit(loop, ctrl, method="compiled", steps=8)
    with pytest.raises(ValueError, match="method"):
        orbit(loop, ctrl, method="fast")
    with pytest.raises(NewtonFailed):  # relative degree 1: no balance, no oscillation
        orbit(Loop.from_coefficients([1.0], [1.0, 1.0]), SuperTwisting(1.0, 1.0), method="compiled")


def test_compiled_from_a_guess_and_from_x0_reach_the_same_orbit():
    loop, ctrl = TABLE_II
    a = orbit(loop, ctrl, method="compiled", rtol=1e-8)
    b = orbit(loop, ctrl, method="compiled", rtol=1e-8, guess=a)
    c = orbit(loop, ctrl, method="compiled", rtol=1e-8, x0=1.0)
    for o in (b, c):
        assert o.period == pytest.approx(a.period, rel=1e-8) and o.amplitude == pytest.approx(a.amplitude, rel=1e-7)


def test_error_divisor_follows_the_levels_order():
    from chatter_gym.orbits._levels import error_divisor

    assert error_divisor(FirstOrderSMC(1.0, hysteresis=0.1)) == 15.0  # h^4
    assert error_divisor(SuperTwisting(1.0, 1.0)) == 3.0  # order ~2.5
    assert error_divisor(PowerFractional(1.0, 1.0 / 3.0)) == 3.0
    assert error_divisor(SuperTwisting(1.0, 1.0, rho=0.4)) == 1.0  # stretch m = 5: order ~1


@pytest.mark.parametrize("loop, ctrl", STA_CASES[:3])
def test_the_reported_error_bounds_the_true_one_grid_phase_included(loop, ctrl):
    """At rtol 1e-6 the grid-phase part dominates (a half-step shift of the grid moves the 128-step
    orbit by 1-3e-6): both methods go on until it is below rtol, and report a bound of the error."""
    from chatter_gym.orbits import LoopFlow
    from chatter_gym.orbits._levels import close_level, phase_spread
    from chatter_gym.orbits._shooting import newton_orbit

    fine = orbit(loop, ctrl, method="compiled", rtol=1e-9)
    for method in ("shooting", "compiled"):
        o = orbit(loop, ctrl, rtol=1e-6, method=method)
        assert max(o.error.values()) <= 1e-6
        for k in QTY:
            assert abs(getattr(o, k) / getattr(fine, k) - 1) <= o.error[k] + fine.error[k], (method, k)
    flow = LoopFlow(loop, ctrl)
    z, T, _, _ = newton_orbit(flow, np.array(fine.state), fine.period, fine.mode, 128, True, tol=1e-12)
    end = close_level(flow, z, T, fine.mode, 128, True, 1e-5)
    assert max(phase_spread(flow, z, T, fine.mode, 128, True, 1e-12, 1e-5, end).values()) > 1e-6
