import math

import numpy as np
import pytest
import scipy.signal as ss
from hb_helpers import printed
from scipy.integrate import solve_ivp

from chatter_gym.hb import harmonic_balance, relay_orbits
from chatter_gym.params import FirstOrderSMC, Loop, TransferFunction

RES = {}


def orbit(mu, M=66.0, b=0.0):
    key = (mu, M, b)
    if key not in RES:
        RES[key] = relay_orbits(Loop.second_order_actuator(mu), M, b)
    return RES[key]


def _simulate_half_period(W, M, b, x0, t_max):
    """Independent check: integrate x' = A x - M B until sigma falls through -b (event)."""
    A, B, C, _ = ss.tf2ss(W.num, W.den)
    B, C = B.ravel(), C.ravel()
    ev = lambda t, x: C @ x + b  # noqa: E731
    ev.terminal, ev.direction = True, -1
    sol = solve_ivp(lambda t, x: A @ x - M * B, (0, t_max), x0, events=ev, rtol=1e-12, atol=1e-14,
                    dense_output=True, method="DOP853")
    return sol, A, B, C


@pytest.mark.parametrize("mu", [0.2, 1e-3])
def test_periodicity_against_independent_integration(mu):
    (s,) = orbit(mu).solutions
    W = Loop.second_order_actuator(mu).W
    A, B, C, _ = ss.tf2ss(W.num, W.den)
    B, C = B.ravel(), C.ravel()
    h = s.extra["half_period"]
    # x0 from the fixed-point equation in tf2ss coordinates, then integrate with an event
    Phi = __import__("scipy.linalg", fromlist=["expm"]).expm(np.block([[A, -66.0 * B[:, None]],
                                                                      [np.zeros((1, A.shape[0] + 1))]]) * h)
    x0 = np.linalg.solve(np.eye(A.shape[0]) + Phi[:-1, :-1], -Phi[:-1, -1])
    sol, *_ = _simulate_half_period(W, 66.0, 0.0, x0, 3 * h)
    assert sol.t_events[0][0] == pytest.approx(h, rel=1e-9)
    assert np.allclose(sol.y_events[0][0], -x0, rtol=1e-8, atol=1e-10 * np.abs(x0).max())
    t = np.linspace(0, h, 20001)
    assert np.max(np.abs(C @ sol.sol(t))) == pytest.approx(s.amplitude, rel=1e-8)
    assert s.residual < 1e-12 and s.stable


def test_scale_invariance_and_power_definition():
    sols = [orbit(mu).solutions[0] for mu in (0.2, 0.1768, 0.125, 0.1)]
    for s, mu in zip(sols, (0.2, 0.1768, 0.125, 0.1)):
        assert s.amplitude / mu == pytest.approx(sols[0].amplitude / 0.2, rel=1e-10)
        assert s.frequency * mu == pytest.approx(sols[0].frequency * 0.2, rel=1e-10)
        assert s.power == pytest.approx(sols[0].power, rel=1e-10)
    s = sols[0]
    # Table V's P = 926.899 is the exact time average of sigma'^2, not A1^2 w^2/2 (922.4) nor the DF's 882.7
    assert abs(s.power - 926.899) < 0.02
    assert abs(s.extra["power_first_harmonic"] - 926.899) > 4


# 000 Table V, FOSMC rows (simulations, delta = 60, M = 66)
TABLE_V = [(0.2, "8.6899", "4.8900"), (0.1768, "7.6819", "5.5317"), (0.125, "5.4312", "7.8240"),
           (0.1, "4.3450", "9.7800")]


@pytest.mark.parametrize("mu,A,w", TABLE_V)
def test_000_table_V_fosmc(mu, A, w):
    """The exact orbit agrees with Table V to 3.5e-5 relative, but not to every printed digit: the printed
    amplitudes are all ~2e-5 high, frequencies ~1e-5 low and P = 926.899 1.6e-5 low (exact 926.914), the
    signature of a small switching delay in the paper's fixed-step simulation. Exact digits reproduced:
    w at mu = 0.2 and 0.1768."""
    (s,) = orbit(mu).solutions
    assert abs(s.amplitude - float(A)) / float(A) < 3.5e-5
    assert abs(s.frequency - float(w)) / float(w) < 1.5e-5
    assert abs(s.power - 926.899) / 926.899 < 2e-5
    assert printed(s.frequency, w) is (mu in (0.2, 0.1768))
    assert not printed(s.amplitude, A)
    assert s.amplitude < float(A) and s.power > 926.899


def test_stability_multipliers_match_finite_difference_poincare_map():
    """The saltation-corrected multipliers equal the eigenvalues of a finite-difference half-period map."""
    W = TransferFunction((1.0, 2.0), tuple(np.polymul([1.0, 1.0], np.polymul([0.1, 1.0], [0.05, 1.0]))))
    M, b = 1.0, 0.01
    (s,) = relay_orbits(W, M, b).solutions
    A, B, C, _ = ss.tf2ss(W.num, W.den)
    B, C = B.ravel(), C.ravel()
    h = s.extra["half_period"]
    import scipy.linalg as sl

    E = sl.expm(np.block([[A, -M * B[:, None]], [np.zeros((1, A.shape[0] + 1))]]) * h)
    x0 = np.linalg.solve(np.eye(A.shape[0]) + E[:-1, :-1], -E[:-1, -1])
    assert C @ x0 == pytest.approx(b, rel=1e-10)

    def half_map(x):
        sol, *_ = _simulate_half_period(W, M, b, x, 5 * h)
        return -sol.y_events[0][0]

    # section {C x = b}: perturb along a basis of ker C
    K = sl.null_space(C[None, :])
    eps = 1e-6 * np.abs(x0).max()
    J = np.column_stack([(half_map(x0 + eps * k) - half_map(x0 - eps * k)) / (2 * eps) for k in K.T])
    fd = np.sort(np.abs(np.linalg.eigvals(np.linalg.lstsq(K, J, rcond=None)[0])))
    ours = np.sort(np.abs(np.asarray(s.extra["multipliers"])))
    assert np.allclose(fd, ours, atol=1e-5)
    assert s.stable == (ours.max() < 1)


def test_exact_agrees_with_df_for_a_good_filter():
    """Resonant low-pass loop: the DF error is of the order of the harmonic ratio |W(3jw)|/(3|W(jw)|)."""
    W = ((1.0,), tuple(np.polymul([1.0, 1.0], [1.0, 0.02, 1.0])))
    for b in (0.0, 0.05):
        ctrl = FirstOrderSMC(1.0, hysteresis=b)
        (d,) = harmonic_balance(W, ctrl).solutions
        (e,) = harmonic_balance(W, ctrl, method="exact").solutions
        tf = TransferFunction(*W)
        ratio = abs(complex(tf(3j * d.frequency))) / (3 * abs(complex(tf(1j * d.frequency))))
        assert ratio < 1e-3
        assert abs(e.frequency - d.frequency) / d.frequency < ratio
        assert abs(e.amplitude - d.amplitude) / d.amplitude < 2 * ratio
        assert abs(e.extra["amplitude_first_harmonic"] - d.amplitude) / d.amplitude < 2 * ratio
        assert e.stable and d.stable


def test_hysteresis_lowers_frequency_and_raises_amplitude():
    (s0,) = orbit(0.01, 1.0, 0.0).solutions
    (s1,) = orbit(0.01, 1.0, 1e-3).solutions
    assert s1.frequency < s0.frequency and s1.amplitude > s0.amplitude


def test_no_orbit_and_bad_input():
    r = relay_orbits(((1.0,), (1.0, 1.0)), 1.0)
    assert not r.exists and "relative degree 1" in r.reason
    (s,) = relay_orbits(((1.0,), (1.0, 1.0)), 1.0, 0.1).solutions  # first order + hysteresis: an orbit
    assert s.amplitude == pytest.approx(0.1, rel=1e-12)
    assert s.frequency == pytest.approx(math.pi / (2 * math.log((1 + 0.1) / (1 - 0.1))) * 2, rel=1e-10)
    with pytest.raises(ValueError, match="loop_or_W"):
        relay_orbits(((1.0, 1.0), (1.0, 2.0)), 1.0)
    with pytest.raises(ValueError, match=r"\bM\b"):
        relay_orbits(((1.0,), (1.0, 1.0, 0.0)), -1.0)
    with pytest.raises(ValueError, match=r"\bb\b"):
        relay_orbits(((1.0,), (1.0, 1.0, 0.0)), 1.0, -0.1)
    with pytest.raises(ValueError, match="method='exact'"):
        harmonic_balance(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0, boundary_layer=0.1), method="exact")


#: The orbit of FOSMC M = 66 on 1/(s (0.1 s + 1)^2) to 20 digits, from the same closed form in 40-digit
#: arithmetic (mpmath): z0 = M (I + e^{Ah})^{-1} (int_0^h e^{As} ds) B with C z0 = 0 solved for h, the
#: amplitude at the root of d(sigma)/dt on the half period, the power by adaptive quadrature of
#: (d sigma/dt)^2 over it (A: the controllable form of 1/(mu s + 1)^2 behind an integrator).
MP_REFERENCE = {"frequency": 9.7800969081472652637, "amplitude": 4.3448684827994355071,
                "power": 926.91439001137572892}


@pytest.mark.parametrize("quantity", sorted(MP_REFERENCE))
def test_closed_form_agrees_with_40_digit_arithmetic(quantity):
    """The double-precision closed form is within 5e-14 (relative) of the 40-digit one: about 200 ulp,
    the cost of the exponentials' squarings and the power's Van Loan pieces."""
    (s,) = orbit(0.1).solutions
    value = {"frequency": s.frequency, "amplitude": s.amplitude, "power": s.power}[quantity]
    assert abs(value - MP_REFERENCE[quantity]) <= 5e-14 * MP_REFERENCE[quantity]
