"""The random held-out set is the committed list, regenerated from the committed seed."""

import math

import numpy as np
import pytest

from agents import heldout


def test_the_committed_random_set_is_regenerated_from_the_declared_seed():
    assert heldout.RANDOM_SEED == 290_029  # the seed declared before scoring: changing it must fail here
    assert tuple(heldout.random_conditions()) == heldout.RANDOM_CONDITIONS
    assert len(heldout.RANDOM_CONDITIONS) == heldout.RANDOM_SIZE == 25


def test_another_seed_gives_another_set():
    assert tuple(heldout.random_conditions(seed=heldout.RANDOM_SEED + 1)) != heldout.RANDOM_CONDITIONS


def test_the_draws_are_log_uniform_over_the_training_ranges():
    # inside the ranges, and the log-position of every coordinate is the generator's uniform draw
    u = np.random.default_rng(heldout.RANDOM_SEED).uniform(size=(25, 3))
    for c, row in zip(heldout.RANDOM_CONDITIONS, u):
        for k, ui in zip(("mu", "Omega", "alpha"), row):
            lo, hi = heldout.TRAINING_RANGES[k]
            assert lo <= c[k] <= hi
            pos = (math.log(c[k]) - math.log(lo)) / (math.log(hi) - math.log(lo))
            assert pos == pytest.approx(ui, abs=1e-5)  # 6 significant digits


def test_the_sets_do_not_meet_and_bad_input_is_refused():
    sets = heldout.heldout_sets()
    grid = {(c["mu"], c["Omega"]) for c in sets["grid"]}
    assert not grid & {(c["mu"], c["Omega"]) for c in sets["random"]}
    with pytest.raises(ValueError, match="n must be"):
        heldout.random_conditions(n=0)
    with pytest.raises(ValueError, match="ranges"):
        heldout.random_conditions(ranges={"mu": (0.0, 1.0), "Omega": (1, 2), "alpha": (1, 2)})
