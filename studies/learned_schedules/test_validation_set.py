"""The validation set of setting A (validation_set.py): off the held-out grid in mu*Omega, inside the training ranges."""

import math

import numpy as np
import pytest

from agents.compare import heldout_conditions
from studies.learned_schedules.validation_set import VALIDATION_X, pooled, pooled_line, validation_conditions


def test_validation_conditions_interleave_the_heldout_grid_in_mu_omega():
    held = np.unique(np.round([c["mu"] * c["Omega"] for c in heldout_conditions()], 12))
    val = np.array([c["mu"] * c["Omega"] for c in validation_conditions()])
    assert len(val) == len(held) - 1 == len(VALIDATION_X)
    # exactly one validation value strictly between each pair of neighbouring held-out values
    assert np.all((val > held[:-1]) & (val < held[1:]))
    np.testing.assert_allclose(val, np.sqrt(held[1:] * held[:-1]), rtol=1e-12)
    omegas = {c["Omega"] for c in heldout_conditions()}
    for c in validation_conditions():
        assert 4e-4 <= c["mu"] <= 0.25 and 0.4 <= c["Omega"] <= 400.0 and c["Omega"] not in omegas
        assert c["alpha"] == 1.0 and math.isfinite(c["mu"])


def _report(mean, mu_star, hbrr):
    return {"summary": {"mean_reward": {"learned": mean, "mu_star_rule": 0.0},
                        "fraction_at_least_mu_star_rule": mu_star, "fraction_at_least_hb_reward_rule": hbrr}}


def test_pooled_is_the_mean_over_runs_of_the_decision_figures():
    p = pooled([_report(2.0, 0.5, 1.0), _report(3.0, 1.0, 0.75), _report(4.0, 0.75, 0.5)])
    assert p["runs"] == 3
    assert p["mean"] == {"mean_reward": 3.0, "fraction_at_least_mu_star_rule": 0.75,
                         "fraction_at_least_hb_reward_rule": 0.75}
    assert p["per_run"]["mean_reward"] == [2.0, 3.0, 4.0]
    assert pooled_line(p) == ("pooled over 3 runs: mean 3.0000, >= mu* rule - 0.01 on 75.0 %, "
                              ">= hb_reward_rule - 0.01 on 75.0 %")
    with pytest.raises(ValueError, match="at least one"):
        pooled([])
