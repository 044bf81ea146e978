"""The decision-cost study's runner on a few conditions: the levers move the kernel steps as they
should, and the default resolution's reward is close to the fine reference's."""

import numpy as np

from studies.decision_cost.decision_cost import FINE, markdown, recipe_kwargs, resolution, run, study


def test_the_levers_move_the_steps_and_the_default_is_close_to_the_fine_reference():
    kw = recipe_kwargs()
    default = run((16, 6, 32, 16), 16, 2, kw)
    half_window = run((8, 3, 32, 16), 16, 2, kw)
    coarse_disturbance = run((16, 6, 32, 8), 16, 2, kw)
    fine = run((16, 6) + FINE, 16, 2, kw)
    # the window is T = periods Tc at the same dt: half the periods, half the steps
    np.testing.assert_allclose(half_window["steps"], 0.5 * default["steps"], rtol=1e-12)
    assert np.all(coarse_disturbance["steps"] <= default["steps"]) and np.any(
        coarse_disturbance["steps"] < default["steps"])
    assert np.all(fine["steps"] > 10 * default["steps"])
    ok = (default["diverged"] == 0) & (fine["diverged"] == 0)
    assert ok.sum() >= 16
    assert np.median(np.abs(default["reward"] - fine["reward"])[ok]) < 1e-2


def test_the_table_has_a_row_per_setting():
    res = study(conditions=2, decisions=1)
    table, by_family = markdown(res).split("\n\n")
    assert len(table.splitlines()) == 2 + len(res["rows"])
    assert len(by_family.splitlines()) == 2 + len(res["resolution"])
    assert res["rows"]["default (16, 6, 32, 16)"]["cost_vs_default"] == 1.0


def test_a_relay_decision_runs_at_32_over_sqrt2_steps_per_measured_period():
    """The step is set by the HB period at the amplitude-optimal STA gains, 2 sqrt(2) pi mu; the relay
    under 1/(mu s + 1)^2 and an integrator chatters at w = 1/mu (its phase is -pi there), so where the
    chattering period sets the step a FOSMC decision has 32 / sqrt(2) = 22.6 steps per period."""
    kw = recipe_kwargs()
    default = run((16, 6, 32, 16), 16, 2, kw)
    res = resolution(default, default)
    fosmc = res["FOSMC"]
    assert fosmc["decisions"] >= 8
    assert 20.0 < fosmc["quantiles"]["50"] < 26.0, fosmc["quantiles"]
    for f in res.values():
        assert abs(sum(b["share"] for b in f["bins"]) - 1.0) < 1e-12
        assert all(b["median"] in (None, 0.0) for b in f["bins"])  # against itself: no difference
