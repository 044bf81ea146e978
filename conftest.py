"""Fixtures shared by the library's tests (tests/) and the studies' (studies/), and the orbits'
tests kept on one pytest-xdist worker."""

import json
from pathlib import Path

import pytest

_ROOT = Path(__file__).resolve().parent
#: Where the tests and doctests of the periodic orbits live. From an empty numba cache, compiling
#: the orbits' paths costs ~2 min of one core (the orbit fuzz's fixture), and two workers running
#: orbit tests at once each compile them: one group, so one worker compiles and the rest load.
ORBIT_TESTS = tuple(_ROOT / d for d in ("chatter_gym/orbits", "tests/orbits", "tests/fuzz/test_fuzz_orbits.py",
                                        "studies/orbits"))


def pytest_collection_modifyitems(config, items):
    """The orbits' tests in one ``xdist_group`` (``--dist loadgroup`` in pyproject.toml's addopts;
    without ``-n`` the mark does nothing)."""
    for item in items:
        path = Path(str(item.fspath)).resolve()
        if any(path == d or d in path.parents for d in ORBIT_TESTS):
            item.add_marker(pytest.mark.xdist_group("orbits"))


def _write_compare_report(path, learned, rule, oracle):
    """A minimal ``compare.json`` at ``path``: one condition per entry of ``rule``, the learned policy,
    both reference rules (the same rewards), the oracle and two HB designs far below."""
    conds = [{"mu": 0.01 * (i + 1), "alpha": 1.0, "Omega": 10.0, "set": "between",
              "policies": {"learned": {"reward": learned[i]}, "mu_star_rule": {"reward": rule[i]},
                           "hb_reward_rule": {"reward": rule[i]}, "oracle": {"reward": oracle[i]},
                           "sta_hb_amplitude": {"reward": -5.0}, "sta_hb_power": {"reward": -5.0}}}
             for i in range(len(rule))]
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps({"model": str(path.parent), "conditions": conds}))
    return path


@pytest.fixture
def compare_report():
    """The writer of a synthetic comparison report: ``compare_report(path, learned, rule, oracle)``."""
    return _write_compare_report
