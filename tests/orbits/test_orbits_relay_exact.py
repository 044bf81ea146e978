"""The relay orbit in closed form (hb/relay_orbit.py, wrapped by orbits/_relay.py): against scipy's expm, the HB module's exact
relay orbit, the shooting orbit and its stability."""

import numpy as np
import pytest
import scipy.linalg as sl
from orbit_systems import fold_loop, h_multiple

from chatter_gym.hb import IdealRelay, harmonic_balance, relay_orbits
from chatter_gym.orbits import LoopFlow, orbit
from chatter_gym.hb.dense import expm_pade6
from chatter_gym.orbits._relay import exact_relay_orbit
from chatter_gym.params import FirstOrderSMC, Loop, SuperTwisting

RELAY_002 = Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (1e-4, 0.01, 1.0))


@pytest.mark.parametrize("scale", [1e-3, 0.3, 3.0, 300.0])
def test_pade_expm_equals_scipy(scale):
    rng = np.random.default_rng(int(scale * 1000))
    for n in (2, 4, 7):
        A = rng.normal(size=(n, n)) * scale
        ref = sl.expm(A)
        # the squarings amplify the approximant's rounding by ~||A||: the reference's accuracy too
        assert np.max(np.abs(expm_pade6(A) - ref)) <= 1e-13 * max(1.0, scale) * np.max(np.abs(ref))


@pytest.mark.parametrize("loop, ctrl", [(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0, hysteresis=0.01)),
                                        (RELAY_002, FirstOrderSMC(1.0)),
                                        (Loop.second_order_actuator(0.01), FirstOrderSMC(2.0))])
def test_exact_relay_orbit_equals_hb_exact_orbit_and_shooting(loop, ctrl):
    o = orbit(loop, ctrl, method="exact")
    (s,) = [x for x in relay_orbits(loop, ctrl.M, ctrl.hysteresis).solutions
            if abs(x.frequency / o.frequency - 1) < 1e-6]
    # two closed forms of the same orbit (scipy's expm there, the Pade approximant here): rounding apart
    for got, want in ((o.period, 2 * s.extra["half_period"]), (o.amplitude, s.amplitude), (o.power, s.power),
                      (o.first_harmonic, s.extra["amplitude_first_harmonic"])):
        assert got == pytest.approx(want, rel=1e-12)
    np.testing.assert_allclose(np.sort(np.abs(o.half_period_multipliers)), np.sort(np.abs(s.extra["multipliers"])),
                               rtol=1e-9, atol=1e-12)
    assert o.stable == s.stable
    # the shooting orbit (RK4, Richardson error < 1e-10): the same orbit, state and multipliers
    shot = orbit(loop, ctrl)
    for q in ("period", "amplitude", "power", "first_harmonic"):
        assert getattr(o, q) == pytest.approx(getattr(shot, q), rel=1e-9), q
    np.testing.assert_allclose(o.section_state, shot.section_state, rtol=0, atol=1e-9 * np.abs(shot.section_state).max())
    np.testing.assert_allclose(np.abs(o.multipliers), np.abs(shot.multipliers), atol=1e-7)
    # the state is on the switching level, sigma rising through +b, in the flow's coordinates
    assert float(LoopFlow(loop, ctrl).sigma(np.asarray(o.state))) == pytest.approx(ctrl.hysteresis, abs=1e-14)
    assert o.steps == 0 and o.section_time == 0.0 and max(o.error.values()) < 1e-12
    rec = o.trajectory  # the kernel's recording of one period from the state
    assert rec["t"][-1] == pytest.approx(o.period, rel=1e-12)
    sampled = np.max(np.abs(rec["sigma"]))  # at 128 points per period: below the sup, close to it
    assert o.amplitude * (1 - 1e-3) < sampled <= o.amplitude * (1 + 1e-9)


def test_exact_relay_orbits_of_h_multiple_from_hb_including_unstable_ones():
    loop = h_multiple()
    exact = relay_orbits(loop, 1.0).solutions
    for h in harmonic_balance(loop, IdealRelay(1.0)).solutions:
        o = orbit(loop, FirstOrderSMC(1.0), method="exact", guess=h)
        (s,) = [x for x in exact if abs(x.frequency / o.frequency - 1) < 1e-6]
        assert o.amplitude == pytest.approx(s.amplitude, rel=1e-12) and o.stable == s.stable
    assert {s.stable for s in exact} == {True, False}


def test_exact_method_refuses_what_it_cannot_solve():
    loop = Loop.second_order_actuator(0.1)
    with pytest.raises(ValueError, match="needs a relay"):
        orbit(loop, SuperTwisting(1.0, 1.0), method="exact")
    with pytest.raises(ValueError, match="needs a relay"):
        orbit(loop, FirstOrderSMC(1.0, boundary_layer=0.01), method="exact")
    with pytest.raises(ValueError, match="symmetric"):
        orbit(loop, FirstOrderSMC(1.0), method="exact", symmetric=False)
    with pytest.raises(ValueError, match="method must be"):
        orbit(loop, FirstOrderSMC(1.0), method="closed")
    with pytest.raises(ValueError, match="frequency must be"):
        exact_relay_orbit(loop, FirstOrderSMC(1.0), -1.0)


def test_exact_method_without_guess_finds_the_stable_orbit_beside_a_fold():
    """Near the fold of the hysteresis path (largest multiplier 0.99) the stable and unstable orbits'
    half periods are closer than a short simulation's period error: Newton from it lands on the
    unstable one, and the settled simulation's period is taken instead, as shooting does."""
    ctrl = FirstOrderSMC(1.0, hysteresis=1.4448134537)
    o = orbit(fold_loop(), ctrl, x0=3.0, method="exact")
    shot = orbit(fold_loop(), ctrl, x0=3.0)
    assert o.stable and shot.stable and 0.98 < o.spectral_radius < 1.0
    assert o.amplitude == pytest.approx(shot.amplitude, rel=1e-8)
    assert o.period == pytest.approx(shot.period, rel=1e-9)


@pytest.mark.parametrize("den, act, M", [
    ((1.0, 2.032861300235357, 0.4784728207877643, 0.857445855254241), (0.06849083613518714, 0.5234150786333429, 1.0),
     0.588501212093124),
    ((1.0, 2.4724612122895033, 0.6522885484494907, 1.4960810021731878), (0.003724974438913337, 0.1220651373474562, 1.0),
     2.06879995260289)])
def test_shootings_estimate_bounds_its_distance_to_the_closed_form(den, act, M):
    """Two random relay loops (seed 101 of studies.orbits.estimate_study, its 14th and 40th): at rtol 1e-8 the
    first two levels (64 and 128 steps) agreed by chance in one quantity, whose estimate (their
    difference over 15) was then 25 and 19 times below its distance to the closed form. Guarded,
    doubled and from three levels on, the estimate bounds every quantity."""
    loop = Loop.from_coefficients((1.0,), den, (1.0,), act)
    ctrl = FirstOrderSMC(M)
    exact = orbit(loop, ctrl, method="exact", x0=1.0)
    o = orbit(loop, ctrl, rtol=1e-8)
    assert o.steps >= 256 and max(o.error.values()) <= 1e-8
    for k in ("period", "amplitude", "power", "first_harmonic"):
        assert abs(getattr(o, k) / getattr(exact, k) - 1) <= o.error[k] + exact.error[k], k


def test_the_closed_forms_power_equals_a_quadrature_on_a_fast_actuator():
    """<sigma'^2> over the half period, sigma' = c [x; 1] along the closed-form arc (u = -M after the
    switch at the base point), by adaptive quadrature of e^(A_b t) in 40 pieces: the closed form's Van
    Loan integral agrees to 1e-12. Before c was scaled to unit length it was 4.7e-11 off here
    (|c| = 512: the block's c c^T part dominated its norm and its squarings)."""
    import scipy.integrate as si

    from chatter_gym.sim.realization import realize

    loop = Loop.from_coefficients((1.0,), (1.0, 2.455388430198742, 2.1065094475863635, 1.5189694594319598), (1.0,),
                                  (1.328072800351752e-05, 0.007288546632496089, 1.0))
    ctrl = FirstOrderSMC(0.77679828424698)
    exact = orbit(loop, ctrl, method="exact", x0=1.0)
    r, h = realize(loop), exact.period / 2
    n = r.n
    Ab = np.zeros((n + 1, n + 1))
    Ab[:n, :n], Ab[:n, n] = r.A, -ctrl.M * r.Bu
    c, z = np.append(r.C @ r.A, -ctrl.M * r.C @ r.Bu), np.append(exact.state, 1.0)
    assert np.linalg.norm(c) > 100
    np.testing.assert_allclose((sl.expm(Ab * h) @ z)[:n], -np.asarray(exact.state), atol=1e-12)  # the half period
    edges = np.linspace(0.0, h, 41)
    total = sum(si.quad(lambda t: float(c @ sl.expm(Ab * t) @ z) ** 2, a, b, epsabs=0, epsrel=1e-13, limit=100)[0]
                for a, b in zip(edges[:-1], edges[1:]))
    assert exact.power == pytest.approx(total / h, rel=1e-12)
