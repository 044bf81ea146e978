import math

import numpy as np
import pytest

from chatter_gym.hb import (IdealRelay, PowerFractionalDF, RelayWithHysteresis, Saturation, SuperTwistingDF,
                            describing_function, power_constant)
from chatter_gym.params import FirstOrderSMC, PowerFractional, SuperTwisting

CASES = [
    (IdealRelay(2.0), [0.01, 0.3, 7.0], [1.0]),
    (RelayWithHysteresis(2.0, 0.1), [0.1001, 0.3, 7.0], [1.0]),
    (Saturation(2.0, 0.1), [0.05, 0.1, 0.3, 7.0], [1.0]),
    (PowerFractionalDF(1.5, 1 / 3), [0.01, 0.3, 7.0], [1.0]),
    (PowerFractionalDF(1.5, 0.8, constant="exact"), [0.01, 0.3], [1.0]),
    (SuperTwistingDF(1.3, 0.7, 0.5), [0.001, 0.3, 7.0], [0.5, 2.0, 300.0]),
    (SuperTwistingDF(1.3, 0.7, 0.7), [0.01, 0.3], [0.5, 30.0]),
]


@pytest.mark.parametrize("df,amps,freqs", CASES, ids=lambda c: type(c).__name__ if hasattr(c, "dA") else "")
def test_analytic_matches_first_harmonic_projection(df, amps, freqs):
    for A in amps:
        for w in freqs:
            N, Nn = complex(df(A, w)), df.numerical(A, w)
            assert abs(N - Nn) <= 1e-9 * abs(N), (A, w, N, Nn)


@pytest.mark.parametrize("df,amps,freqs", CASES, ids=lambda c: type(c).__name__ if hasattr(c, "dA") else "")
def test_derivatives_match_finite_differences(df, amps, freqs):
    for A in amps:
        for w in freqs:
            if isinstance(df, Saturation) and abs(A - df.eps) < 1e-6:
                continue  # kink of the saturation DF at A = eps
            h = 1e-6 * A
            lo = max(A - h, df.min_amplitude + 1e-12)
            fd = (complex(df(A + h, w)) - complex(df(lo, w))) / (A + h - lo)
            assert abs(complex(df.dA(A, w)) - fd) <= 1e-5 * abs(fd) + 1e-12
            fw = (complex(df(A, w * (1 + 1e-6))) - complex(df(A, w * (1 - 1e-6)))) / (2e-6 * w)
            assert abs(complex(df.dw(A, w)) - fw) <= 1e-5 * abs(fw) + 1e-12 * abs(complex(df(A, w)))
            assert complex(df.ds(A, w)) == pytest.approx(-1j * complex(df.dw(A, w)))


def test_constants():
    exact = 2 * math.gamma(1.25) / (math.sqrt(math.pi) * math.gamma(1.75))
    assert power_constant(0.5) == pytest.approx(exact, rel=1e-15)
    assert f"{power_constant(0.5):.5f}" == "1.11284"
    assert power_constant(0.5, "paper") == 1.1128        # 002 eq. (9), 000 eq. (15)
    assert power_constant(1 / 3, "paper") == 1.159       # 002 eq. (4)
    assert f"{power_constant(1 / 3):.3f}" == "1.160"     # the exact value; 002 truncates to 1.159
    assert power_constant(0.7, "paper") == power_constant(0.7)  # no printed value: exact


def test_002_eq12_negative_reciprocal():
    """002 eq. (12) with its printed coefficients 0.8986 and 1.3092 - but 1.0282, not the printed
    1.1329, in the imaginary part: 4/(pi 1.1128^2) = 1.0282 (misprint in 002 eq. 12)."""
    lam, gam = 0.6, 0.8
    df = SuperTwistingDF(lam, gam, constant="paper")
    for a, w in [(2.33e-4, 66.16), (0.1, 3.0), (5.0, 0.2)]:
        m = complex(-1 / df(a, w))
        den = 1 + 1.3092 * gam ** 2 / lam ** 2 / (a * w * w)
        good = -(0.8986 * math.sqrt(a) / lam + 1j * 1.0282 * gam / lam ** 2 / w) / den
        bad = -(0.8986 * math.sqrt(a) / lam + 1j * 1.1329 * gam / lam ** 2 / w) / den
        assert abs(m - good) < 1e-4 * abs(m)
        assert abs(m.imag - bad.imag) > 1e-2 * abs(m.imag)


def test_sta_dft_real_part_is_power_fractional():
    st, pf = SuperTwistingDF(2.0, 3.0, 0.5), PowerFractionalDF(2.0, 0.5)
    assert complex(st(0.2, 5.0)).real == pytest.approx(complex(pf(0.2)).real, rel=1e-15)
    assert complex(st(0.2, 5.0)).imag == pytest.approx(-4 * 3.0 / (math.pi * 0.2 * 5.0), rel=1e-15)


def test_hysteresis_reciprocal_is_horizontal_line():
    df = RelayWithHysteresis(3.0, 0.2)
    m = -1 / df(np.geomspace(0.2001, 50, 20))
    assert np.allclose(m.imag, -math.pi * 0.2 / 12, rtol=1e-13)


def test_factory():
    assert isinstance(describing_function(FirstOrderSMC(1.0)), IdealRelay)
    assert isinstance(describing_function(FirstOrderSMC(1.0, hysteresis=0.1)), RelayWithHysteresis)
    sat = describing_function(FirstOrderSMC(2.0, boundary_layer=0.5))
    assert isinstance(sat, Saturation) and sat.eps == 0.5 and sat.M == 2.0
    assert isinstance(describing_function(SuperTwisting(1.0, 1.0)), SuperTwistingDF)
    assert isinstance(describing_function(SuperTwisting(1.0, 0.0)), PowerFractionalDF)
    assert describing_function(PowerFractional(2.0, 0.25), "paper").rho == 0.25
    with pytest.raises(ValueError, match="controller"):
        describing_function("relay")


@pytest.mark.parametrize("make,name", [
    (lambda: IdealRelay(-1.0), "M"), (lambda: RelayWithHysteresis(1.0, -0.1), "b"),
    (lambda: Saturation(1.0, 0.0), "eps"), (lambda: PowerFractionalDF(0.0), "beta"),
    (lambda: PowerFractionalDF(1.0, 1.0), "rho"), (lambda: SuperTwistingDF(1.0, 0.0), "k2"),
    (lambda: SuperTwistingDF(float("nan"), 1.0), "k1"), (lambda: power_constant(0.5, "rounded"), "constant"),
    (lambda: IdealRelay(1.0)(0.0), "A"), (lambda: RelayWithHysteresis(1.0, 0.5)(0.4), "A"),
    (lambda: SuperTwistingDF(1.0, 1.0)(1.0, -2.0), "w"),
])
def test_bad_input_names_parameter(make, name):
    with pytest.raises(ValueError, match=rf"\b{name}\b"):
        make()
