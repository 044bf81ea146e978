"""The validation set of setting A (agents/validation.py): off the held-out grid in mu*Omega, inside the training ranges."""

import math

import numpy as np

from agents.compare import heldout_conditions
from agents.validation import VALIDATION_X, validation_conditions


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
