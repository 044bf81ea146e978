"""`chatter-gym hb` and `chatter-gym design`: JSON and text output, and their errors."""

import argparse
import json

import pytest

from chatter_gym.cli.hb import add_design_parser, add_hb_parser


def run(argv, capsys):
    p = argparse.ArgumentParser(prog="chatter-gym")
    sub = p.add_subparsers(dest="cmd", required=True)
    add_hb_parser(sub)
    add_design_parser(sub)
    args = p.parse_args(argv)
    rc = args.func(args)
    return rc, capsys.readouterr()


def test_hb_json(capsys):
    rc, out = run(["hb", "--controller", "fosmc", "--M", "66", "--mu", "0.2", "--json"], capsys)
    d = json.loads(out.out)
    assert rc == 0 and d["reason"] == "" and len(d["solutions"]) == 1
    s = d["solutions"][0]
    assert {"amplitude", "frequency", "power", "stable"} <= set(s)
    assert s["frequency"] == pytest.approx(5.0, rel=1e-12) and s["stable"] is True


def test_hb_exact_and_none(capsys):
    rc, out = run(["hb", "--controller", "fosmc", "--M", "66", "--mu", "0.2", "--method", "exact", "--json"], capsys)
    s = json.loads(out.out)["solutions"][0]
    assert rc == 0 and s["power"] == pytest.approx(926.914, abs=1e-3) and "power_first_harmonic" in s
    rc, out = run(["hb", "--controller", "fosmc", "--plant-num", "1", "--plant-den", "1,1", "--json"], capsys)
    d = json.loads(out.out)
    assert rc == 0 and d["solutions"] == [] and "relative degree 1" in d["reason"]
    rc, out = run(["hb", "--method", "exact"], capsys)
    assert rc == 2 and "exact" in out.err


def test_design(capsys):
    rc, out = run(["design", "--delta", "60", "--Delta", "60", "--mu", "1", "--constant", "paper", "--round", "3",
                   "--json"], capsys)
    d = json.loads(out.out)
    assert rc == 0 and d["k1_coefficient"] == pytest.approx(2.127)
    assert d["power"] == pytest.approx(28246.93, abs=0.01) and d["fosmc"]["power"] == pytest.approx(882.7102, abs=1e-4)
    rc, out = run(["design", "--Delta", "1", "--objective", "power"], capsys)
    assert rc == 0 and "1.5040 sqrt(Delta)" in out.out
    rc, out = run(["design", "--Delta", "-1"], capsys)
    assert rc == 2 and "Delta" in out.err
