"""Pseudo-arclength continuation through a fold of relay orbits, located against a direct scan."""

import math

import numpy as np
import pytest
from orbit_systems import fold_loop
from scipy.optimize import minimize_scalar

from chatter_gym.hb.relay_orbit import _RelayLoop
from chatter_gym.orbits import continuation, parameter_family
from chatter_gym.params import FirstOrderSMC, Loop, SuperTwisting


def _scanned_fold(loop) -> float:
    r"""Largest hysteresis b with a symmetric relay orbit near w = 0.74: b(h) = C x0(h) of the closed
    form (relay_orbit.py, b = 0) on a dense grid of half-periods, refined around the grid maximum."""
    L = _RelayLoop(loop.W, 1.0, 0.0)
    hs = np.linspace(math.pi / 1.0, math.pi / 0.5, 1001) * L.w0
    g = np.array([L.f(h) for h in hs])
    k = int(np.argmax(g))
    r = minimize_scalar(lambda h: -L.f(h), bracket=(hs[k - 1], hs[k], hs[k + 1]), tol=1e-12)
    return -r.fun


def test_fold_of_relay_orbits_located_against_direct_scan():
    loop = fold_loop()
    fam, b0 = parameter_family(loop, FirstOrderSMC(1.0, hysteresis=1.40), "hysteresis")
    br = continuation(fam, b0, 1.6, name="hysteresis", ds=0.1, max_points=16, steps=256)
    folds = [b for b in br.bifurcations if b.kind == "fold"]
    assert len(folds) == 1
    b_star = _scanned_fold(loop)
    assert folds[0].parameter == pytest.approx(b_star, rel=1e-6)
    # stable before the fold, unstable after it (a multiplier went out through +1), parameter turned back
    k = folds[0].index
    assert np.all(br.stable[:k]) and not np.any(br.stable[k + 1:])
    assert br.parameter.max() <= b_star + 1e-9 and br.parameter[-1] < br.parameter[k]


def test_continuation_in_mu_reaches_the_end_value_and_scales():
    """STA on 1/(s(mu s+1)^2): exact scaling, T ~ mu and A ~ mu^2 along the branch (no special points)."""
    fam, mu0 = parameter_family(Loop.second_order_actuator(0.02), SuperTwisting(2.127 * math.sqrt(10.0), 11.0),
                                "mu")
    br = continuation(fam, mu0, 0.03, name="mu", ds=0.2, steps=256)
    assert br.parameter[-1] == pytest.approx(0.03, rel=1e-12) and br.reason.startswith("reached")
    np.testing.assert_allclose(br.period / br.parameter, br.period[0] / br.parameter[0], rtol=1e-6)
    np.testing.assert_allclose(br.amplitude / br.parameter ** 2, br.amplitude[0] / br.parameter[0] ** 2, rtol=1e-6)
    assert np.all(br.stable) and br.bifurcations == ()


def test_branch_stops_where_the_parameter_leaves_its_valid_range():
    """Continued toward hysteresis 0, the trial steps overshoot below 0 (the family refuses them) and
    the branch ends near b = 0 with the family's reason instead of raising out of the corrector. A
    target the family refuses (b < 0) is refused before any work (test_continuation_options.py)."""
    fam, b0 = parameter_family(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0, hysteresis=0.01), "hysteresis")
    br = continuation(fam, b0, 0.0, name="hysteresis", ds=0.5, steps=128, ds_min=1e-3)
    assert "hysteresis must be finite and >= 0" in br.reason and br.parameter.min() >= 0
    assert br.parameter[-1] < 1e-4


def test_bad_parameter_name_is_a_clear_error():
    with pytest.raises(ValueError, match="unknown continuation parameter"):
        parameter_family(Loop.second_order_actuator(0.1), FirstOrderSMC(1.0), "gain")
    with pytest.raises(ValueError, match="paper-000 loop"):
        parameter_family(fold_loop(), FirstOrderSMC(1.0), "mu")


@pytest.mark.parametrize("old, new, kind", [
    ([0.5, 0.2], [-1.05, 0.2], "period-doubling"),
    ([0.9 + 0.3j, 0.9 - 0.3j], [0.96 + 0.3j, 0.96 - 0.3j], "neimark-sacker"),
    ([0.95, 0.1], [1.02, 0.1], "branch-point"),
])
def test_stability_changes_are_classified_by_the_crossing_multiplier(old, new, kind):
    from chatter_gym.orbits._continuation import _crossings

    class _Fam:
        d = 2

    (b,) = _crossings(np.array(old), np.array(new), np.array([0.0, 0.0, 1.0, 0.3]), 5, _Fam(), [])
    assert b.kind == kind and b.parameter == 0.3 and b.index == 5
