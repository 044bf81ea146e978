"""Real stability changes on a continuation branch, located against direct computations.

Both loops are ``unstable_resonance_loop(a)`` (orbit_systems.py), continued in a = plant_den[1]:
the relay's symmetry-breaking pitchfork and STA's Neimark-Sacker point. Each location is checked
against a dense scan of the multiplier (orbit() at its default accuracy, secant to the crossing) and
against simulation alone: beyond the point the simulated motion leaves the orbit (an asymmetric
orbit, a torus) with a size whose square grows linearly in the distance, which extrapolates to zero
at the point; before it, the simulation settles on the symmetric orbit.
"""

import numpy as np
import pytest
from orbit_systems import unstable_resonance_loop

from chatter_gym.hb import harmonic_balance
from chatter_gym.orbits import LoopFlow, orbit
from chatter_gym.orbits import continuation, parameter_family
from chatter_gym.params import FirstOrderSMC, Loop, SuperTwisting

RELAY, STA = FirstOrderSMC(1.0), SuperTwisting(9.0, 7.5)


def _guess(a, ctrl):
    loop = unstable_resonance_loop(a)
    return min(harmonic_balance(loop, ctrl).solutions, key=lambda s: abs(s.frequency - 2.07))


def _scanned_crossing(ctrl, a0, a1, g):
    """The parameter where g(orbit) = 0, by the secant method on orbits at the default rtol 1e-10."""
    o = orbit(unstable_resonance_loop(a0), ctrl, guess=_guess(a0, ctrl))
    f0 = g(o)
    o = orbit(unstable_resonance_loop(a1), ctrl, guess=o)
    f1 = g(o)
    for _ in range(12):
        a0, f0, a1 = a1, f1, a1 - f1 * (a1 - a0) / (f1 - f0)
        o = orbit(unstable_resonance_loop(a1), ctrl, guess=o)
        f1 = g(o)
        if abs(f1) < 1e-13:
            break
    return a1


def _zero_of_square(a, size):
    """Where size^2, linear in the parameter near a supercritical bifurcation, extrapolates to 0."""
    s2 = np.square(size)
    return a[0] - s2[0] * (a[1] - a[0]) / (s2[1] - s2[0])


def _settled_run(a, ctrl, periods, spp, record=False):
    """The loop from 1e-3 off the symmetric orbit, after ``periods`` periods (steps T/spp): the
    metrics of the next 40 periods (or every step of them)."""
    loop = unstable_resonance_loop(a)
    o = orbit(loop, ctrl, guess=_guess(a, ctrl), rtol=1e-6)
    flow = LoopFlow(loop, ctrl)
    z = np.array(o.state) * (1 + 1e-3 * np.linspace(1.0, -0.5, len(o.state)))
    e = flow.advance(z[None], [o.mode], periods * o.period, periods * spp)
    out = flow.advance(e.z, e.modes, 40 * o.period, 40 * spp, measure=not record, record_every=int(record))
    return o, out.metrics


def _asymmetry(a):
    """max sigma + min sigma of the settled relay loop (sup|sigma| - half peak-to-peak, times 2)."""
    o, m = _settled_run(a, RELAY, 800, 256)
    return 2 * float(m["amplitude"][0] - m["half_peak_to_peak"][0]), o.amplitude


def _peak_spread(a):
    """Spread of sigma's maximum from period to period of the settled STA loop (0 on the orbit)."""
    o, m = _settled_run(a, STA, 1000, 512, record=True)
    s = m["record"][0][:, 1]
    up = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    k = np.array([i + 1 + int(np.argmax(s[i + 1:j + 1])) for i, j in zip(up[:-1], up[1:])])
    y0, y1, y2 = s[k - 1], s[k], s[k + 1]
    peaks = y1 + 0.125 * (y2 - y0) ** 2 / (2 * y1 - y0 - y2)  # the parabola's vertex
    return float(peaks.max() - peaks.min()), o.amplitude


def test_relay_symmetry_breaking_located_against_scan_and_simulation():
    fam, a0 = parameter_family(unstable_resonance_loop(0.8), RELAY, "plant_den[1]")
    br = continuation(fam, a0, 0.4, name="a", guess=_guess(0.8, RELAY), ds=0.2, steps=256)
    (b,) = br.bifurcations
    assert b.kind == "symmetry-breaking"
    # the half-period multiplier through -1 (the full-period one through +1): scan of orbit()
    a_scan = _scanned_crossing(RELAY, 0.55, 0.6, lambda o: min(x.real for x in o.half_period_multipliers) + 1)
    assert b.parameter == pytest.approx(a_scan, rel=1e-7)
    assert np.all(br.stable[:b.index]) and not np.any(br.stable[b.index:])
    # simulation: symmetric before the point, asymmetric after it, asymmetry^2 linear in a
    x_before, amp = _asymmetry(b.parameter + 0.02)
    assert abs(x_before) < 1e-10 * amp
    da = np.array([0.01, 0.02])
    sizes = [_asymmetry(b.parameter - x)[0] for x in da]
    assert min(sizes) > 0.1 * amp
    assert _zero_of_square(b.parameter - da, sizes) == pytest.approx(b.parameter, rel=1e-4)


def test_sta_neimark_sacker_located_against_scan_and_simulation():
    fam, a0 = parameter_family(unstable_resonance_loop(0.3), STA, "plant_den[1]")
    br = continuation(fam, a0, 0.15, name="a", guess=_guess(0.3, STA), ds=0.2, steps=256)
    (b,) = br.bifurcations
    assert b.kind == "neimark-sacker"
    k = b.index
    # the full-period pair leaves at +-64 degrees (+-148 for the half period): far from +1 and -1
    lam = min(br.multipliers[k], key=lambda x: abs(abs(x) - 1))
    assert 55 < abs(np.degrees(np.angle(lam))) < 75
    # |multiplier| = 1 by a scan of orbit(): STA multipliers are accurate to ~1e-5 only (studies/orbits/README.md),
    # and d|multiplier|/da ~ 0.5, so either location is good to ~1e-4 (they differ by 7e-5 here)
    a_scan = _scanned_crossing(STA, 0.20, 0.22, lambda o: abs(o.half_period_multipliers[0]) - 1)
    assert b.parameter == pytest.approx(a_scan, rel=5e-4)
    assert np.all(br.stable[:k]) and not np.any(br.stable[k:])
    # simulation (512 steps per period): on the orbit before the point, on a torus after it
    spread, amp = _peak_spread(b.parameter + 0.02)
    assert spread < 2e-5 * amp  # the parabola's own error at 512 samples per period, ~(2 pi / 512)^3
    da = np.array([0.01, 0.02])
    sizes = [_peak_spread(b.parameter - x)[0] for x in da]
    assert min(sizes) > 0.3 * amp
    assert _zero_of_square(b.parameter - da, sizes) == pytest.approx(b.parameter, rel=2e-3)


def _asymmetric_relay_orbit(a):
    """One of the two asymmetric relay orbits past the pitchfork: where the loop settles from 1e-3
    off the (unstable) symmetric orbit, solved over the full period."""
    loop = unstable_resonance_loop(a)
    o = orbit(loop, RELAY, guess=_guess(a, RELAY), rtol=1e-6)
    flow = LoopFlow(loop, RELAY)
    z = np.array(o.state) * (1 + 1e-3 * np.linspace(1.0, -0.5, len(o.state)))
    e = flow.advance(z[None], [o.mode], 600.3 * o.period, 600 * 256)
    return orbit(loop, RELAY, guess=(e.z[0], o.period, int(e.modes[0])), symmetric=False)


@pytest.fixture(scope="module")
def asymmetric_orbit():
    return _asymmetric_relay_orbit(0.3)


def test_asymmetric_relay_branch_neimark_sacker_at_the_exact_point_then_period_doubling(asymmetric_orbit):
    r"""The asymmetric relay orbit past the pitchfork, continued over its full period.

    Liouville: the monodromy's determinant is :math:`e^{\mathrm{tr}(A) T} = e^{-aT}` times the
    saltation determinants :math:`\dot\sigma^+/\dot\sigma^-`, which are 1 here (relative degree 3:
    :math:`\dot\sigma = CAx` is continuous at a switch). So the two multipliers multiply to
    :math:`e^{-aT}`, and while they are a complex pair they leave the circle exactly at a = 0. Past it
    they meet on the negative axis outside the circle, and the inner one comes back through -1: a
    period doubling of an orbit that is already unstable (one multiplier stays outside), which only
    a multiplier scan can confirm (no simulation stays near it)."""
    asym = asymmetric_orbit
    assert abs(asym.amplitude - 0.4025) < 1e-3 and asym.stable
    fam, a0 = parameter_family(unstable_resonance_loop(0.3), RELAY, "plant_den[1]")
    br = continuation(fam, a0, -0.1, name="a", guess=asym, symmetric=False, ds=0.1, steps=512)
    ns, pd = br.bifurcations
    assert ns.kind == "neimark-sacker" and abs(ns.parameter) < 1e-7
    assert pd.kind == "period-doubling"
    for a, T, m in zip(br.parameter, br.period, br.multipliers):
        assert np.prod(m).real == pytest.approx(np.exp(-a * T), rel=1e-7)
    assert np.all(br.stable[:ns.index]) and not np.any(br.stable[ns.index:])

    def inner_real_plus_one(o):  # the real multiplier nearer the circle, + 1 (complex: its modulus)
        m = np.array(o.multipliers)
        x = max(m, key=lambda v: v.real) if np.all(np.abs(m.imag) < 1e-9) else -abs(m[0])
        return x.real + 1

    o = asym
    for a in np.linspace(0.25, -0.05, 7):  # follow the branch to the scan's start
        o = orbit(unstable_resonance_loop(a), RELAY, guess=o, symmetric=False, rtol=1e-8)
    a0, a1 = -0.06, -0.075
    o0 = orbit(unstable_resonance_loop(a0), RELAY, guess=o, symmetric=False)
    o1 = orbit(unstable_resonance_loop(a1), RELAY, guess=o0, symmetric=False)
    f0, f1 = inner_real_plus_one(o0), inner_real_plus_one(o1)
    for _ in range(12):
        a0, f0, a1 = a1, f1, a1 - f1 * (a1 - a0) / (f1 - f0)
        o1 = orbit(unstable_resonance_loop(a1), RELAY, guess=o1, symmetric=False)
        f1 = inner_real_plus_one(o1)
        if abs(f1) < 1e-12:
            break
    assert pd.parameter == pytest.approx(a1, rel=1e-6)


def _period_two_alternation(b, guess):
    """|difference of successive peaks of sigma| of the settled relay loop at plant_den[2] = b (0 on a
    period-1 orbit, the size of the period-2 orbit past a period doubling), and the orbit there."""
    loop = Loop.from_coefficients([1.0], [1.0, 0.3, b, -2.7])
    o = orbit(loop, RELAY, guess=guess, symmetric=False, rtol=1e-6)
    flow = LoopFlow(loop, RELAY)
    z = np.array(o.state) * (1 + 1e-3 * np.linspace(1.0, -0.5, len(o.state)))
    e = flow.advance(z[None], [o.mode], 600 * o.period, 600 * 256)
    s = flow.advance(e.z, e.modes, 20 * o.period, 20 * 256, record_every=1).metrics["record"][0][:, 1]
    up = np.flatnonzero((s[:-1] < 0) & (s[1:] >= 0))
    k = np.array([i + 1 + int(np.argmax(s[i + 1:j + 1])) for i, j in zip(up[:-1], up[1:])])
    y0, y1, y2 = s[k - 1], s[k], s[k + 1]
    peaks = y1 + 0.125 * (y2 - y0) ** 2 / (2 * y1 - y0 - y2)
    return float(np.max(np.abs(np.diff(peaks[-8:])))), o


def test_stable_period_doubling_of_the_asymmetric_relay_orbit(asymmetric_orbit):
    """W = 1/(s^3 + 0.3 s^2 + b s - 2.7), the asymmetric relay orbit continued in b = plant_den[2]
    from 4.6 down: its complex pair meets on the negative axis inside the circle, and one multiplier
    goes out through -1 while the other stays at ~-0.3. Past the point the loop settles on a period-2
    orbit (alternating peaks), whose size squared is linear in b."""
    fam, b0 = parameter_family(unstable_resonance_loop(0.3), RELAY, "plant_den[2]")
    br = continuation(fam, b0, 3.2, name="b", guess=asymmetric_orbit, symmetric=False, ds=0.1, steps=256)
    (pd,) = br.bifurcations
    assert pd.kind == "period-doubling"
    assert np.all(br.stable[:pd.index]) and not np.any(br.stable[pd.index:])
    inner = min(br.multipliers[pd.index], key=lambda x: abs(x))
    assert abs(inner) < 0.5  # only one multiplier left the circle: a stable orbit lost its stability

    def real_plus_one(o):
        return min(x.real for x in o.multipliers) + 1

    o = asymmetric_orbit
    for b in np.linspace(4.4, 3.5, 5):  # follow the branch to the scan's start
        o = orbit(Loop.from_coefficients([1.0], [1.0, 0.3, b, -2.7]), RELAY, guess=o, symmetric=False, rtol=1e-8)
    b0, b1 = 3.42, 3.39
    o0 = orbit(Loop.from_coefficients([1.0], [1.0, 0.3, b0, -2.7]), RELAY, guess=o, symmetric=False)
    o1 = orbit(Loop.from_coefficients([1.0], [1.0, 0.3, b1, -2.7]), RELAY, guess=o0, symmetric=False)
    f0, f1 = real_plus_one(o0), real_plus_one(o1)
    for _ in range(12):
        b0, f0, b1 = b1, f1, b1 - f1 * (b1 - b0) / (f1 - f0)
        o1 = orbit(Loop.from_coefficients([1.0], [1.0, 0.3, b1, -2.7]), RELAY, guess=o1, symmetric=False)
        f1 = real_plus_one(o1)
        if abs(f1) < 1e-12:
            break
    assert pd.parameter == pytest.approx(b1, rel=1e-7)
    # simulation: period 1 before the point, period 2 after it
    alt, o_before = _period_two_alternation(pd.parameter + 0.02, o1)
    assert alt < 1e-9 * o_before.amplitude
    db = np.array([0.01, 0.02])
    sizes = [_period_two_alternation(pd.parameter - x, o1)[0] for x in db]
    assert min(sizes) > 0.03 * o_before.amplitude  # the small positive lobe alternates by ~20%
    assert _zero_of_square(pd.parameter - db, sizes) == pytest.approx(pd.parameter, rel=1e-3)
