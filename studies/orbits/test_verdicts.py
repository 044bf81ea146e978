"""The verdicts on 000's disturbed cells quoted in the reproduce notes come out of a fresh, short run."""

import re

import pytest

from chatter_gym.orbits import forced_dynamics
from studies.orbits.verdicts import table_cells
from chatter_gym.reproduce.notes import DYNAMICS


def _quoted(text: str) -> float:
    return float(re.search(r"exponent x mu = ([+-][0-9.e-]+)", text).group(1))


@pytest.mark.parametrize("key", sorted(DYNAMICS))
def test_quoted_verdict_matches_a_short_run(key):
    table, ctrl, muOm = key
    cell = next(c for c in table_cells() if c[0] == table and c[1].split()[0] == ctrl and c[2] == 1.0)
    _, _, _, loop, controller, dist = cell
    assert loop.mu * dist.Omega == pytest.approx(muOm)
    # the 0-1 test needs a long series for a period-5 lock (K = 0.96, 0.20, 0.04 at 100, 200, 400 points)
    n = 400 if key == ("IV", "FOSMC", 0.125) else 100
    r = forced_dynamics(loop, controller, dist, iterations=n, transient_periods=1000, blocks=5)
    word = DYNAMICS[key].split(":")[0].split(",")[0]
    assert r.verdict.split(" ")[0] == word
    assert (r.zero_one > 0.8) if word == "chaotic" else (r.zero_one < 0.2)  # the 0-1 test agrees
    lam = r.exponent * loop.mu
    assert abs(lam - _quoted(DYNAMICS[key])) <= 3 * r.error * loop.mu + 1e-3 * abs(lam)
