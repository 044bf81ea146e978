"""What a newcomer reads: plain help texts, one flag per switch, every preset and table named, and a
"did you mean" for a misspelled subcommand, choice or option."""

import re
from pathlib import Path

import pytest
import yaml

from chatter_gym.cli import main
from chatter_gym.cli.main import SUBCOMMANDS, build_parser, did_you_mean, missing_extra

PARSER = build_parser()
RL_INSTALLED = not missing_extra("rl")
needs_rl = pytest.mark.skipif(not RL_INSTALLED, reason="needs the 'rl' extra")


def _error(argv, capsys) -> str:
    with pytest.raises(SystemExit) as e:
        main(argv)
    assert e.value.code == 2
    return capsys.readouterr().err


def test_every_subcommand_module_is_in_the_cli_package():
    assert all(c.module.startswith("chatter_gym.cli.") for c in SUBCOMMANDS if c.name != "orbit")


def test_the_top_help_is_plain_text():
    text = PARSER.format_help()
    assert "chatter-gym: chattering in sliding-mode control" in text
    assert not re.search(r":(mod|func|class|data):|``", text)
    assert all(c.name in text for c in SUBCOMMANDS)


def test_no_help_text_cites_a_tracker_issue():
    for name, sub in PARSER.commands.items():
        assert not re.search(r"\bissue \d+", sub.format_help(), re.IGNORECASE), name


@needs_rl
def test_train_and_demo_list_every_preset_of_the_hyperparameter_file():
    from agents.config import HYPERPARAMS_FILE

    tree = yaml.safe_load(Path(HYPERPARAMS_FILE).read_text())
    presets = {p for block in tree.values() if isinstance(block, dict) for p in (block.get("presets") or {})}
    assert len(presets) > 3
    for name in ("train", "demo"):
        text = " ".join(PARSER.commands[name].format_help().split())
        assert all(p in text for p in presets), name


@needs_rl
def test_a_misspelled_preset_names_the_closest_one(capsys):
    err = _error(["train", "--preset", "quik"], capsys)
    assert "invalid choice: 'quik'" in err and "did you mean 'quick'?" in err


@needs_rl
def test_the_oracle_table_is_one_switch_with_a_default_per_command():
    for name, default in (("compare", True), ("demo", False)):
        sub = PARSER.commands[name]
        actions = [a for a in sub._actions if a.dest == "table"]
        assert len(actions) == 1 and set(actions[0].option_strings) == {"--table", "--no-table"}
        argv = ["--model", "m"] if name == "compare" else []
        assert sub.parse_args(argv).table is default
        assert sub.parse_args([*argv, "--table"]).table is True
        assert sub.parse_args([*argv, "--no-table"]).table is False


def test_design_tells_the_two_disturbance_bounds_apart():
    text = " ".join(PARSER.commands["design"].format_help().split())
    assert "--delta BOUND_F bound on |F|" in text and "--Delta BOUND_DF bound on |dF/dt|" in text


def test_a_misspelled_subcommand_gets_a_suggestion(capsys):
    err = _error(["simulat"], capsys)
    assert "invalid choice: 'simulat'" in err and "did you mean 'simulate'?" in err
    assert "did you mean" not in _error(["zzzzzz"], capsys)


def test_a_misspelled_option_gets_a_suggestion(capsys):
    err = _error(["simulate", "--t-finall", "1"], capsys)
    assert "usage: chatter-gym simulate" in err and "unrecognized arguments: --t-finall 1" in err
    assert "did you mean --t-final?" in err
    err = _error(["hb", "--contoller", "sta", "--jsn"], capsys)
    assert "did you mean --controller (for --contoller), --json (for --jsn)?" in err
    err = _error(["hb", "--controller", "stx"], capsys)
    assert "did you mean 'sta'?" in err


def test_did_you_mean():
    assert did_you_mean("--sed", ["--seed", "--out"]) == "--seed"
    assert did_you_mean("--zzz", ["--seed", "--out"]) is None


def test_an_unknown_table_names_the_valid_ones(capsys):
    assert main(["reproduce", "--table", "IX"]) == 2
    err = capsys.readouterr().err
    assert "no table 'IX'" in err and "valid tables: I, II, III, IV, V, text, 'Example 1'" in err
    assert main(["reproduce", "--paper", "002", "--table", "II"]) == 2
    assert "valid tables: 'Example 1', I;" in capsys.readouterr().err
    help_text = " ".join(PARSER.commands["reproduce"].format_help().split())
    assert "paper 000: I, II, III, IV, V, text; paper 002: 'Example 1', I" in help_text


def test_table_names_are_case_insensitive():
    from chatter_gym.cli.reproduce import _cells

    cells = _cells("000", ["ii", "Text"])
    assert cells and {c.table for c in cells} == {"II", "text"}
