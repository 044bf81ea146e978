import math
import warnings

import pytest
from hb_helpers import printed

from chatter_gym.hb import (critical_mu, design_sta, finite_time_conditions, fosmc_closed_form, k1_min_amplitude,
                            k1_min_power, sta_closed_form)
from chatter_gym.params import Loop


@pytest.mark.parametrize("constant", ["exact", "paper"])
def test_000_text_gains(constant):
    assert printed(k1_min_amplitude(1.0, constant), "2.028")                 # eq. (20)
    assert printed(k1_min_power(1.0, constant), "1.434")                     # eq. (23)
    assert printed(design_sta(1.0, None, "amplitude", constant=constant).k1_coefficient, "2.127")  # (21)
    assert printed(design_sta(1.0, None, "power", constant=constant).k1_coefficient, "1.504")      # (24)
    assert k1_min_amplitude(7.0, constant) == pytest.approx(k1_min_amplitude(1.0, constant) * math.sqrt(7.0))


def test_000_remark_2_and_3_predictions():
    d = design_sta(1.0, 1.0, "amplitude", constant="paper", round_coefficient=3)  # Delta = mu = 1
    assert printed(d.amplitude, "5.6023") and printed(d.power, "7.8464")
    assert d.frequency * math.sqrt(2) == pytest.approx(1.0, abs=1e-5)
    exact = design_sta(1.0, 1.0, "amplitude")  # the true optimum: omega = 1/(mu sqrt 2), P = 7.8463
    assert exact.frequency * math.sqrt(2) == pytest.approx(1.0, rel=1e-14)
    assert printed(exact.amplitude, "5.6023") and printed(exact.power, "7.8463")
    p = design_sta(1.0, 1.0, "power", constant="paper", round_coefficient=3)
    assert printed(p.amplitude, "6.3025") and printed(p.power, "6.6203")
    assert design_sta(1.0, 1.0, "power").frequency * math.sqrt(3) == pytest.approx(1.0, rel=1e-14)
    # scaling A ~ Delta mu^2, P ~ Delta^2 mu^2
    d2 = design_sta(10.0, 0.01, "amplitude", constant="paper", round_coefficient=3)
    assert d2.amplitude == pytest.approx(d.amplitude * 10 * 1e-4, rel=1e-12)
    assert d2.power == pytest.approx(d.power * 100 * 1e-4, rel=1e-12)


def test_000_critical_mu():
    d = design_sta(1.0, None, "amplitude", delta=1.0)
    assert d.mu_star_amplitude == pytest.approx(0.125, rel=1e-12)               # eq. (27): M/(8 k2)
    p = design_sta(1.0, None, "power", delta=1.0)
    # eq. (30) prints 0.1924: the value is 0.192450..., printed truncated (it rounds to 0.1925)
    assert math.floor(p.mu_star_power * 1e4) == 1924 and printed(p.mu_star_power, "0.19245")
    # mu* scales as delta/Delta
    assert design_sta(4.0, None, delta=2.0).mu_star_amplitude == pytest.approx(0.125 * 2 / 4, rel=1e-12)
    # at mu* the closed forms agree
    cf_f, cf_s = fosmc_closed_form(1.1, d.mu_star_amplitude), sta_closed_form(d.k1, d.k2, d.mu_star_amplitude)
    assert cf_f.amplitude == pytest.approx(cf_s.amplitude, rel=1e-12)
    cf_f, cf_s = fosmc_closed_form(1.1, p.mu_star_power), sta_closed_form(p.k1, p.k2, p.mu_star_power)
    assert cf_f.power == pytest.approx(cf_s.power, rel=1e-12)


def test_utkin_example():
    delta = Delta = 60.0
    f = fosmc_closed_form(1.1 * delta, 1.0)
    assert printed(f.amplitude, "42.017") and f.frequency == 1.0 and printed(f.power, "882.7102")
    d = design_sta(Delta, 1.0, "amplitude", delta=delta, constant="paper", round_coefficient=3)
    assert printed(d.amplitude, "336.135") and printed(d.power, "28246.93")
    assert d.frequency * math.sqrt(2) == pytest.approx(1.0, abs=1e-5)
    assert printed(d.mu_star_amplitude, "0.125") and printed(d.mu_star_power, "0.1768")    # eq. (34)
    # the unrounded optimum gives 28246.72, not the printed 28246.93
    assert printed(design_sta(Delta, 1.0, "amplitude").power, "28246.72")
    assert printed(critical_mu(66.0, d.k1, d.k2, "power", "paper"), "0.1768")


def test_remark_4_warning():
    assert finite_time_conditions(2.127, 1.1, 1.0)["finite_time_stable"]
    assert not finite_time_conditions(1.4, 1.0, 0.5)["k1_gt_sqrt2_sqrt_k2"]
    with pytest.warns(UserWarning, match="Remark 4"):
        design_sta(1.0, 0.01, "power", k2_factor=0.9)                 # k2 < Delta
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        design_sta(1.0, 0.01, "amplitude")
        design_sta(1.0, 0.01, "power")                                # 1.504 > 1.483: satisfied


def test_numerical_design_general_loop_matches_closed_form():
    for obj in ("amplitude", "power"):
        num = design_sta(10.0, 0.01, obj, loop=Loop.second_order_actuator(0.01))
        ref = design_sta(10.0, 0.01, obj)
        assert num.k1 == pytest.approx(ref.k1, rel=1e-6)
        assert getattr(num, obj) == pytest.approx(getattr(ref, obj), rel=1e-10)


def test_numerical_design_without_interior_optimum():
    loop = Loop.from_coefficients((1.0, 1.0), (1.0, 1.0, 1.0), (1.0,), (0.01, 1.0))  # relative degree 2
    with pytest.raises(ValueError, match="k1_bounds"):
        design_sta(10.0, None, "power", loop=loop)


def test_bad_input():
    with pytest.raises(ValueError, match="Delta"):
        design_sta(-1.0)
    with pytest.raises(ValueError, match="objective"):
        design_sta(1.0, objective="energy")
    with pytest.raises(ValueError, match="k2"):
        k1_min_amplitude(0.0)
    with pytest.raises(ValueError, match="mu"):
        sta_closed_form(1.0, 1.0, 0.0)
