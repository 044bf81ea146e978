"""Fixtures shared by the library's tests (tests/) and the studies' (studies/)."""

import json

import pytest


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
