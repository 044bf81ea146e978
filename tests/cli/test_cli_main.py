"""The ``chatter-gym`` command: a static list of subcommands; an uninstalled extra is named."""

import pytest

from chatter_gym.cli import main as cli_main
from chatter_gym.cli.main import EXTRAS, SUBCOMMANDS, build_parser


def test_every_subcommand_of_the_static_list_is_in_the_parser():
    choices = build_parser()._subparsers._group_actions[0].choices
    assert list(choices) == [c.name for c in SUBCOMMANDS]
    assert {"simulate", "hb", "design", "orbit", "reproduce", "sweep", "evaluate", "train", "compare",
            "demo"} == set(choices)


@pytest.mark.parametrize("command", ["train", "compare", "demo"])
def test_without_the_rl_extra_a_command_says_which_extra_to_install(command, monkeypatch, capsys):
    monkeypatch.setitem(EXTRAS, "rl", ("a_module_that_is_not_installed",))
    assert cli_main([command, "--preset", "quick", "--anything"]) == 2
    err = capsys.readouterr().err
    assert "pip install 'chatter-gym[rl]'" in err and "a_module_that_is_not_installed" in err


def test_unknown_options_of_an_installed_command_are_still_errors(capsys):
    with pytest.raises(SystemExit):
        cli_main(["simulate", "--no-such-option"])
    assert "unrecognized arguments: --no-such-option" in capsys.readouterr().err


def test_the_error_boundary_one_line_for_an_expected_failure_a_traceback_for_a_bug(monkeypatch, capsys):
    import errno

    from chatter_gym.cli import reproduce

    def fail_with(exc):
        def run(*args, **kwargs):
            raise exc
        return run

    expected = [(ValueError("--x: bad\nsecond line"), "--x: bad; second line"),
                (FileNotFoundError(errno.ENOENT, "No such file or directory", "f.yml"), "f.yml: No such file or directory"),
                (PermissionError(errno.EACCES, "Permission denied", "out/r.csv"), "out/r.csv: Permission denied")]
    for exc, text in expected:
        monkeypatch.setattr(reproduce, "evaluate", fail_with(exc))
        assert cli_main(["reproduce", "--table", "I"]) == 2
        err = capsys.readouterr().err
        assert err.strip().splitlines() == [f"chatter-gym reproduce: error: {text}"]
    for bug in (KeyError("k"), TypeError("t"), AttributeError("a"), RuntimeError("r")):
        monkeypatch.setattr(reproduce, "evaluate", fail_with(bug))
        with pytest.raises(type(bug)):
            cli_main(["reproduce", "--table", "I"])
