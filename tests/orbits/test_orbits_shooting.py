"""Periodic orbits by shooting: against the exact relay orbit, long simulation and Floquet theory."""

import math

import numpy as np
import pytest
from orbit_systems import fold_loop
from orbit_systems import h_multiple
from orbit_systems import table_cases

from chatter_gym.hb import IdealRelay, Saturation, harmonic_balance, relay_orbits
from chatter_gym.orbits import LoopFlow, NewtonFailed, orbit
from chatter_gym.orbits import harmonic_balance_floquet
from chatter_gym.params import FirstOrderSMC, Loop, PowerFractional, SuperTwisting
from chatter_gym.sim import simulate
from chatter_gym.sim import step_size


def _exact_quantities(s):
    return {"period": s.period, "amplitude": s.amplitude, "power": s.power,
            "first_harmonic": s.extra["amplitude_first_harmonic"]}


def _assert_matches_exact(o, s, rtol=1e-9):
    for k, v in _exact_quantities(s).items():
        assert getattr(o, k) == pytest.approx(v, rel=rtol), k
    # the same multipliers: the half-period map's, from the saltation matrices (relay_orbit.py)
    ours = np.sort(np.abs(o.half_period_multipliers))
    ref = np.sort(np.abs(s.extra["multipliers"]))
    np.testing.assert_allclose(ours, ref, atol=1e-7)
    assert o.stable == s.stable


def test_relay_with_hysteresis_equals_exact_orbit():
    loop = Loop.second_order_actuator(0.1)
    o = orbit(loop, FirstOrderSMC(1.0, hysteresis=0.01))
    (s,) = relay_orbits(loop, 1.0, 0.01).solutions
    _assert_matches_exact(o, s)
    assert max(o.error.values()) < 1e-9  # the Richardson estimate says so too
    # the state reported at the section lies on the switching level sigma = +b
    flow = LoopFlow(loop, FirstOrderSMC(1.0, hysteresis=0.01))
    assert float(flow.sigma(np.asarray(o.section_state))) == pytest.approx(0.01, rel=1e-9)
    assert 0 < o.section_time < o.period


def test_unstable_relay_orbits_of_h_multiple_equal_exact_orbits():
    """All three exact relay orbits of H_multiple, two of them unstable: shooting from HB's DF guess."""
    loop = h_multiple()
    exact = relay_orbits(loop, 1.0).solutions
    hb = harmonic_balance(loop, IdealRelay(1.0)).solutions
    assert len(exact) == len(hb) == 3
    for s in exact:
        guess = min(hb, key=lambda h: abs(h.frequency - s.frequency))
        _assert_matches_exact(orbit(loop, FirstOrderSMC(1.0), guess=guess), s)


@pytest.mark.parametrize("label", ["II/III k1=1.5sqrt(10)", "II/III k1=2.127sqrt(10)", "V sta mu=0.1768"])
def test_sta_orbit_equals_long_simulation(label):
    """The simulation (step / 4: its own discretisation error < 2e-7 here) settles on the orbit."""
    _, loop, ctrl, _ = next(c for c in table_cases() if c[0] == label)
    o = orbit(loop, ctrl)
    s = simulate(loop, ctrl, dt=step_size(loop) / 4, rtol=1e-9, max_windows=60)
    assert max(o.error.values()) < 1e-9
    assert 2 * math.pi / s.frequency == pytest.approx(o.period, rel=1e-6)
    for k in ("amplitude", "power", "first_harmonic"):
        assert getattr(s, k) == pytest.approx(getattr(o, k), rel=1e-6), k
    assert o.stable and o.symmetric


PAPER_002_PLANT = ((1.0, 1.0), (1.0, 1.0, 1.0))


@pytest.mark.parametrize("actuator, ctrl", [(((1.0,), (0.01, 1.0)), SuperTwisting(0.6, 0.8)),
                                            (((1.0,), (1e-4, 0.01, 1.0)), PowerFractional(1.0, 1.0 / 3.0))])
def test_general_loop_orbit_equals_long_simulation(actuator, ctrl):
    """Paper 002's plant (s+1)/(s^2+s+1) with its actuators: slowly attracting orbits (multiplier ~0.9)."""
    loop = Loop.from_coefficients(*PAPER_002_PLANT, *actuator)
    o = orbit(loop, ctrl)
    s = simulate(loop, ctrl, dt=step_size(loop) / 4, rtol=1e-9, max_windows=60)
    # at max_steps (32768 per half period) the grid-phase spread of |sigma|^rho orbits is ~1e-9:
    # 5e-10 (STA) to 1.3e-9 (PFSM) here, reported honestly since the estimate includes it
    assert max(o.error.values()) < 2e-9 and 0.85 < o.spectral_radius < 1
    for k in ("frequency", "amplitude", "power", "first_harmonic"):
        assert getattr(s, k) == pytest.approx(getattr(o, k), rel=1e-6), k


@pytest.mark.parametrize("rho", [0.5, 1.0 / 3.0])
def test_symmetric_and_full_period_shooting_agree(rho):
    loop = Loop.second_order_actuator(0.01)
    ctrl = SuperTwisting(1.5 * math.sqrt(10.0), 11.0, rho=rho)
    a = orbit(loop, ctrl)
    b = orbit(loop, ctrl, guess=a, symmetric=False)
    # within the two solves' own error estimates (both stop at max_steps with ~1e-9: the STA levels
    # converge at order ~2.5 and the grid phase at ~1.5, and the estimate now counts both)
    for k in ("period", "amplitude"):
        assert abs(getattr(b, k) / getattr(a, k) - 1) <= a.error[k] + b.error[k], k
        assert a.error[k] + b.error[k] < 1e-8, k
    # STA multipliers are accurate to ~1e-5 only: over FD steps 1e-6 .. 1e-3 they spread by ~1e-5
    # (the stretched event steps make the kernel's flow map smooth to ~1e-10, not 1e-13 as for the
    # relay, whose multipliers match the saltation-matrix ones to 1e-9; studies/orbits/README.md)
    np.testing.assert_allclose(np.sort(np.abs(b.multipliers)), np.sort(np.abs(a.multipliers)), atol=5e-5)
    assert a.stable and b.stable


def test_floquet_stability_on_h_multiple():
    """Loeb calls the saturation cycle at w = 1.327 stable; its orbit has a multiplier outside the circle."""
    res = harmonic_balance_floquet(h_multiple(), Saturation(1.0, 1.0))
    by_w = {round(s.frequency, 3): s for s in res.solutions}
    assert set(by_w) == {0.444, 1.327}
    assert by_w[0.444].stable and by_w[0.444].loeb_stable
    assert not by_w[1.327].stable and by_w[1.327].loeb_stable
    assert by_w[1.327].extra["floquet"]["spectral_radius"] > 1.1
    # the true stable orbit is 11% below the DF amplitude (the cross-check's simulation: 4.47)
    assert by_w[0.444].extra["floquet"]["amplitude"] == pytest.approx(4.4745, rel=1e-4)
    d = res.to_dict()["solutions"][1]
    assert d["loeb_stable"] is True and d["stable"] is False


def test_newton_reports_failure_instead_of_a_wrong_orbit():
    loop = Loop.second_order_actuator(0.1)
    with pytest.raises(ValueError, match="guess"):
        orbit(loop, FirstOrderSMC(1.0), guess="nonsense")
    with pytest.raises(NewtonFailed):
        # relative degree 1 with an ideal relay: a sliding mode, no oscillation to start from
        orbit(Loop.from_coefficients([1.0], [1.0, 1.0]), FirstOrderSMC(1.0))


def test_newton_fails_fast_where_it_converges_on_a_point_of_the_wrong_end_mode(monkeypatch):
    """HB's stable solution for the fold loop at b = 1.44 is far from the orbit: Newton converges (residual
    ~1e-16) on a point whose half period ends without the switch. It used to iterate there to maxiter
    (30 residuals) at each of the three first-level step counts; now it fails after two converged steps."""
    loop, ctrl = fold_loop(), FirstOrderSMC(1.0, hysteresis=1.44)
    guess = max((s for s in harmonic_balance(loop, ctrl).solutions if s.stable), key=lambda s: s.amplitude)
    calls = []
    advance = LoopFlow.advance
    monkeypatch.setattr(LoopFlow, "advance", lambda self, *a, **k: calls.append(1) or advance(self, *a, **k))
    with pytest.raises(NewtonFailed, match="end mode"):
        orbit(loop, ctrl, rtol=1e-6, guess=guess)
    assert len(calls) <= 3 * 15, len(calls)
    # the stable orbit itself, from the default (simulation) guess, is unaffected
    assert orbit(loop, ctrl, rtol=1e-6, x0=3.0).stable


def test_section_time_from_the_kernels_up_marker_agrees_with_the_recorded_period():
    """The section crossing is taken from the kernel's event search in the metrics run; the trajectory
    (recorded only when read) crosses the level there too (cubic through the recorded points)."""
    import sys

    orbit_module = sys.modules["chatter_gym.orbits._orbit"]
    loop, ctrl = Loop.second_order_actuator(0.1), FirstOrderSMC(1.0, hysteresis=0.01)
    o = orbit(loop, ctrl, rtol=1e-8)
    tr = o.trajectory
    h = tr["t"][1] - tr["t"][0]
    assert tr["t"][0] == 0.0 and tr["t"][-1] == pytest.approx(o.period, rel=1e-12)
    assert abs(o.section_time - orbit_module._section_guess(LoopFlow(loop, ctrl), tr)) < 1e-4 * h


def test_the_simulation_guess_survives_a_window_of_under_two_periods():
    """A random STA loop (seed 11 of the locked path's sweep) whose describing-function period estimate
    (1.06 s) is 2.6 times short of the orbit's (2.75 s): the guess's windows (5 estimates) hold under
    two periods, and the recorded window met one up marker only, so its frequency was 0 and shooting
    raised ZeroDivisionError. The recorded window now holds three settled periods at least; the orbit
    is the compiled path's within the two estimates."""
    a1, a0, mu, k1, k2 = 2.944649553962186, 0.6930774378571302, 0.04050053178986901, 1.6804943063568132, 1.0713029050527891
    loop = Loop.from_coefficients([1.0], [1.0, a1, a0], [1.0], [mu * mu, 2 * mu, 1.0])
    ctrl = SuperTwisting(k1, k2)
    ref = orbit(loop, ctrl, rtol=1e-8)
    o = orbit(loop, ctrl, method="compiled", rtol=1e-8)
    assert ref.period == pytest.approx(2.7535, rel=1e-4)
    for k in ("period", "amplitude", "power", "first_harmonic"):
        assert abs(getattr(o, k) / getattr(ref, k) - 1) <= o.error[k] + ref.error[k], k


def test_a_guess_run_that_switches_at_the_step_stops_at_once():
    """PFSM (rho = 1/3) under 002's plant and 1/(0.5 s + 1): no describing-function balance, and the
    guess's run switches ~7 times a step (0.28 steps per measured period): shooting says so after two
    windows instead of running its 200 twice (32 s; 0.5 s now), and the compiled path's balances
    agree that there is no orbit."""
    loop = Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (0.5, 1.0))
    ctrl = PowerFractional(5.0, 1.0 / 3.0)
    with pytest.raises(NewtonFailed, match="switches at the step's own scale"):
        orbit(loop, ctrl)
    with pytest.raises(NewtonFailed, match="no stable orbit from the describing-function balances"):
        orbit(loop, ctrl, method="compiled")
