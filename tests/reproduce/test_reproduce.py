"""Reproduction of the papers' tables: a representative subset, asserting the issue's tolerances."""

import argparse
import json

import pytest

from chatter_gym.reproduce import evaluate, paper_key, registry
from chatter_gym.cli.reproduce import add_reproduce_parser


def _pick(cells, **match):
    return [c for c in cells if all(m in getattr(c, k) for k, m in match.items())]


def test_table_ii_simulations_within_0p1_percent():
    cells = evaluate(_pick(registry("000", ["II"]), row="Simulations"))
    assert len(cells) == 9
    for c in cells:
        assert abs(c.rel_error) <= 1e-3, (c.row, c.column, c.sim_value, c.published)
        assert c.status == "reproduced"


def test_table_v_mu_0p1_within_0p1_percent():
    cells = evaluate(_pick(registry("000", ["V"]), column="mu=0.1"))
    cells = [c for c in cells if c.column == "mu=0.1"]
    assert len(cells) == 6
    for c in cells:
        assert abs(c.rel_error) <= 1e-3, (c.row, c.sim_value, c.published)


def test_table_iii_hb_row_uses_printed_constant():
    cells = evaluate(_pick(registry("000", ["III"]), row="HB"))
    ok = [c for c in cells if c.status == "reproduced"]
    assert len(ok) == 6  # the other three are the documented 'trailing 5 dropped' roundings
    for c in cells:
        assert abs(c.rel_error) < 1e-4


def test_table_i_subset_and_explained_cell():
    cells = [c for c in registry("000", ["I"]) if c.row == "STA mu=0.1" or c.row == "STA mu=0.01"]
    cells = [c for c in cells if c.column in ("Omega=1",)]
    evaluate(cells)
    good, odd = cells[1], cells[0]
    assert good.row == "STA mu=0.01" and abs(good.rel_error) <= 5e-3
    # mu = 0.1, Omega = 1: quasi-periodic; the printed 1.243e-1 must lie in the range of per-window
    # sups (the documented explanation), and the cell must not be marked reproduced
    assert odd.status == "differs"
    r = odd.sim_result
    assert r.window_min <= odd.published <= r.amplitude
    assert "scaling symmetry" in odd.note


def test_002_simulated_frequencies_within_0p5_percent():
    cells = [c for c in registry("002", ["I"]) if c.row == "Omega (simulations)" and c.column.startswith("STA")]
    evaluate(cells)
    assert [c.published for c in cells] == [64.96, 54.14]
    for c in cells:
        assert abs(c.rel_error) <= 5e-3
        half = c.extra_results["half_dt"].frequency
        assert abs(half / c.sim_value - 1) < 1e-5  # converged in dt


def test_json_schema(capsys):
    parser = argparse.ArgumentParser()
    add_reproduce_parser(parser.add_subparsers())
    args = parser.parse_args(["reproduce", "--paper", "perez-ventura-fridman-fosmc-vs-sta", "--table", "text", "--json"])
    assert args.func(args) == 0
    out = json.loads(capsys.readouterr().out)
    keys = {"paper", "table", "row", "column", "quantity", "published", "hb", "simulated", "rel_error", "status", "note"}
    assert out["cells"] and all(set(c) == keys for c in out["cells"])
    assert {c["status"] for c in out["cells"]} <= {"reproduced", "differs"}
    assert all(c["status"] == "reproduced" or c["note"] for c in out["cells"])


def test_paper_names():
    assert paper_key("002") == "002" and paper_key("boiko-fridman-2005-continuous-smc.txt") == "002"
    with pytest.raises(ValueError, match="paper"):
        paper_key("003")
    with pytest.raises(ValueError, match="table"):
        registry("000", ["VII"])
