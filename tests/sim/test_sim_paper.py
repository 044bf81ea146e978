"""Simulated cells of paper 000's Tables II, III and V (F = 0), within 0.1%, and the exact relay
orbit against the simulator to 1e-5."""

import math

import pytest

from chatter_gym import Disturbance, FirstOrderSMC, Loop, SuperTwisting, simulate_batch
from chatter_gym.hb import relay_orbits

# (k1 / sqrt(Delta), printed A, w, P): Tables II and III, Delta = 10, k2 = 1.1 Delta, mu = 0.01
TABLE_II_III = [
    (1.5, 6.395e-3, 57.099, 6.786e-2), (2.127, 5.653e-3, 70.299, 8.009e-2), (2.5, 5.799e-3, 75.781, 9.784e-2),
    (1.0, 9.688e-3, 41.789, 8.416e-2), (1.504, 6.383e-3, 57.203, 6.781e-2), (2.0, 5.676e-3, 68.076, 7.573e-2),
]
# Table V, delta = Delta = 60: mu, FOSMC (A, w, P), STA (A, w, P)
TABLE_V = [
    (0.2, (8.6899, 4.8900, 926.899), (13.5615, 3.5153, 1152.394)),
    (0.1768, (7.6819, 5.5317, 926.899), (10.5999, 3.9764, 900.6406)),
    (0.125, (5.4312, 7.8240, 926.899), (5.2987, 5.6242, 450.360)),
    (0.1, (4.3450, 9.7800, 926.899), (3.3911, 7.0302, 288.2422)),
]


@pytest.fixture(scope="module")
def runs():
    loops, ctrls, expected = [], [], []
    for c, A, w, P in TABLE_II_III:
        loops.append(Loop.second_order_actuator(0.01))
        ctrls.append(SuperTwisting(c * math.sqrt(10.0), 11.0))
        expected.append((f"II/III k1={c}", A, w, P))
    for mu, fo, st in TABLE_V:
        loops += [Loop.second_order_actuator(mu)] * 2
        ctrls += [FirstOrderSMC(66.0), SuperTwisting(2.127 * math.sqrt(60.0), 66.0)]
        expected += [(f"V fosmc mu={mu}", *fo), (f"V sta mu={mu}", *st)]
    return expected, simulate_batch(loops, ctrls, Disturbance())


def test_tables_II_III_V_within_0_1_percent(runs):
    expected, results = runs
    for (label, A, w, P), r in zip(expected, results):
        assert r.steady and not r.diverged, label
        for name, printed, ours in (("amplitude", A, r.amplitude), ("frequency", w, r.frequency),
                                    ("power", P, r.power)):
            assert abs(ours - printed) / printed < 1e-3, f"{label} {name}: {ours} vs printed {printed}"


def test_table_V_power_is_mean_square_rate_not_first_harmonic(runs):
    """Which definition Table V used: P = <(dsigma/dt)^2> matches to 2e-5, A1^2 w^2/2 is 0.5% off."""
    expected, results = runs
    fosmc = [r for (lab, *_), r in zip(expected, results) if lab.startswith("V fosmc")]
    for r in fosmc:
        assert abs(r.power - 926.899) / 926.899 < 2e-5
        assert abs(r.power_first_harmonic - 926.899) / 926.899 > 4e-3


@pytest.mark.parametrize("mu", [0.2, 0.1768, 0.125, 0.1, 0.01])
@pytest.mark.parametrize("b", [0.0, 0.05])
def test_exact_relay_orbit_agrees_with_simulation(mu, b):
    """The exact symmetric orbit (matrix exponentials, chatter_gym.hb) and the simulator agree to
    1e-5 in amplitude, frequency and power, with and without hysteresis."""
    loop = Loop.second_order_actuator(mu)
    M = 66.0
    hyst = b * 2 * M * mu / math.pi  # a fraction of the chattering amplitude
    exact = relay_orbits(loop, M, b=hyst).solutions
    stable = [s for s in exact if s.stable]
    assert len(stable) == 1
    s = stable[0]
    r = simulate_batch([loop], [FirstOrderSMC(M, hysteresis=hyst)], Disturbance())[0]
    assert r.steady
    for ours, ref in ((r.amplitude, s.amplitude), (r.frequency, s.frequency), (r.power, s.power)):
        assert abs(ours - ref) / ref < 1e-5


def test_exact_relay_orbit_general_loop():
    """Paper 002's plant (s+1)/(s^2+s+1) with the second-order actuator: exact orbit vs simulation."""
    loop = Loop.from_coefficients([1, 1], [1, 1, 1], [1], [1e-4, 1e-2, 1])
    s = [x for x in relay_orbits(loop, 1.0).solutions if x.stable][0]
    r = simulate_batch([loop], [FirstOrderSMC(1.0)], Disturbance())[0]
    for ours, ref in ((r.amplitude, s.amplitude), (r.frequency, s.frequency), (r.power, s.power)):
        assert abs(ours - ref) / ref < 1e-5
    assert abs(r.frequency - 99.26) / 99.26 < 5e-3  # 002 Table I, simulated column
