"""Fuzz suite over the CLI, in-process ``main()``: ``simulate``, ``hb`` and ``design`` with hostile
flag values. Contract: exit 0 with one complete, valid JSON object on stdout; or exit 2 (our
ValueError or argparse's error) with an error on stderr that names the flag or parameter, and
nothing on stdout. Never a traceback, never a hang."""

import json

import pytest
from fuzz_strategies import FUZZ, TEXT
from hypothesis import given
from hypothesis import strategies as st

from chatter_gym.cli import main

SCALAR_FLAGS = {
    "simulate": ["--mu", "--M", "--hysteresis", "--boundary-layer", "--k1", "--k2", "--beta", "--rho", "--alpha",
                 "--Omega", "--x0", "--t-final", "--dt"],
    "hb": ["--mu", "--M", "--hysteresis", "--boundary-layer", "--k1", "--k2", "--beta", "--rho", "--alpha", "--Omega"],
    "design": ["--mu", "--alpha", "--Omega", "--delta", "--Delta", "--k2-factor", "--round"],
}
LIST_FLAGS = ["--plant-num", "--plant-den", "--actuator-num", "--actuator-den"]
CONTROLLERS = ["sta", "fosmc", "pfsm"]


@st.composite
def argvs(draw):
    cmd = draw(st.sampled_from(sorted(SCALAR_FLAGS)))
    argv = [cmd, "--json"]
    if cmd != "design":
        argv += ["--controller", draw(st.sampled_from(CONTROLLERS))]
    for flag in draw(st.lists(st.sampled_from(SCALAR_FLAGS[cmd]), max_size=3, unique=True)):
        argv.append(f"{flag}={draw(TEXT)}")  # "=": a leading minus is a value, not a flag
    if draw(st.booleans()):
        lists = draw(st.lists(st.sampled_from(LIST_FLAGS), min_size=1, max_size=3, unique=True))
        for flag in lists:
            argv.append(f"{flag}={draw(st.sampled_from(['1', '1,0', '1,1', '1,2,1,0', '1000', '0.01,1', '1,-1', '']))}")
    return argv


def _names_something(err: str, argv) -> bool:
    words = {a.split("=")[0].lstrip("-").replace("-", "_") for a in argv[1:]} | {"loop", "plant", "actuator", "num",
                                                                                   "den", "dt", "t_final", "Delta"}
    return any(w and w in err.replace("-", "_") for w in words)


@FUZZ
@given(argv=argvs())
def test_cli_answers_or_names_the_problem(argv, capsys, no_hang, cheap_budget):
    no_hang()
    try:
        rc = main(argv)
    except SystemExit as e:  # argparse: usage error, exit 2, message on stderr
        rc = e.code
        out, err = capsys.readouterr()
        assert rc == 2 and "error" in err and out == "", argv
        return
    out, err = capsys.readouterr()
    if rc == 0:
        data = json.loads(out)  # complete and valid, or this raises
        assert isinstance(data, dict) and "non_finite" in data
    else:
        assert rc == 2 and out == "" and "error" in err, (argv, err)
        assert _names_something(err, argv), (argv, err)


@pytest.mark.parametrize("argv", [["simulate", "--json", "--t-final", "1e12"], ["hb", "--json", "--k1", "1e300"],
                                  ["design", "--json", "--delta", "1e300"]])
def test_cli_report_examples_obey_the_contract(argv, capsys):
    assert main(argv) == 2
    out, err = capsys.readouterr()
    assert out == "" and _names_something(err, argv)
