"""The ``chatter-gym`` command: one subcommand per task, one module of :mod:`chatter_gym.cli` per group.

The subcommands are a static table (:data:`SUBCOMMANDS`). Those that need an optional extra are
listed whether or not it is installed: without it they say which extra to install instead of
disappearing into argparse's "invalid choice". A misspelled subcommand, choice or option gets a
"did you mean" (:class:`Parser`).

:func:`main` is the one boundary for expected failures (:mod:`chatter_gym.cli.errors`): a bad value,
file or output, a loop without an orbit, a Ray that does not start, each become one line
``chatter-gym COMMAND: error: MESSAGE`` naming the flag or file, and exit status 2. Any other
exception is a bug and stays a traceback.
"""

from __future__ import annotations

import argparse
import difflib
import importlib
import importlib.util
import re
import shlex
import sys
from collections.abc import Collection
from dataclasses import dataclass

from ..numba_cache import COMPILE_SECONDS
from .errors import describe_error, expected_errors

__all__ = ["main", "build_parser", "SUBCOMMANDS", "EXTRAS", "Subcommand", "Parser", "DESCRIPTION", "did_you_mean"]

#: What ``chatter-gym --help`` says first (plain text: argparse prints it as it is).
DESCRIPTION = f"""\
chatter-gym: chattering in sliding-mode control. Predict it with harmonic balance (hb, design),
measure it in simulation (simulate, orbit), regenerate the papers' tables (reproduce, sweep), and
learn gain schedules against it (train, compare, demo; evaluate scores the baselines).

The first command that simulates compiles the numba kernel once (about {COMPILE_SECONDS['chatter_gym']} s of CPU, said on
stderr); later runs load it from the cache. 'chatter-gym COMMAND --help' lists a command's options."""

#: The import names each optional extra of pyproject.toml provides.
EXTRAS = {"rl": ("stable_baselines3", "torch", "yaml"), "ray": ("yaml", "tqdm")}


@dataclass(frozen=True)
class Subcommand:
    """A subcommand: ``module.adder(subparsers)`` adds its parser; ``help`` is what ``chatter-gym
    --help`` lists (the adder's own ``help``, so the listing is the same whether or not the parser is
    built; tests/cli check); ``extra`` is the optional dependency group it needs (None: core)."""

    name: str
    module: str
    adder: str
    help: str
    extra: str | None = None


SUBCOMMANDS = (
    Subcommand("simulate", "chatter_gym.cli.simulate", "add_simulate_parser", "measure chattering in simulation"),
    Subcommand("hb", "chatter_gym.cli.hb", "add_hb_parser",
               "harmonic-balance prediction of chattering (A, w, P, stability)"),
    Subcommand("design", "chatter_gym.cli.hb", "add_design_parser",
               "STA gains minimising the HB amplitude or power (paper 000 III.E-F)"),
    Subcommand("orbit", "chatter_gym.cli.orbit", "add_orbit_parser",
               "exact periodic orbit, Floquet multipliers, continuation"),
    Subcommand("reproduce", "chatter_gym.cli.reproduce", "add_reproduce_parser",
               "regenerate the tables of papers 000 and 002 beside the printed values"),
    Subcommand("sweep", "chatter_gym.cli.sweep", "add_sweep_parser",
               "a grid of loops x controllers x simulate/hb/oracle into a resumable table", extra="ray"),
    Subcommand("evaluate", "chatter_gym.cli.evaluate", "add_evaluate_parser",
               "score baselines and saved SB3 models on pinned conditions"),
    Subcommand("train", "chatter_gym.cli.rl", "add_train_parser", "train a PPO gain schedule", extra="rl"),
    Subcommand("compare", "chatter_gym.cli.rl", "add_compare_parser",
               "learned schedule vs every baseline on held-out conditions", extra="rl"),
    Subcommand("demo", "chatter_gym.cli.rl", "add_demo_parser",
               "the main job: quick PPO training + comparison with the baselines", extra="rl"),
)


def missing_extra(extra: str | None) -> list[str]:
    """The import names of ``extra`` that are not installed (empty for core subcommands)."""
    return [m for m in EXTRAS.get(extra, ()) if importlib.util.find_spec(m) is None] if extra else []


def did_you_mean(word: str, candidates) -> str | None:
    """The candidate closest to ``word`` (:func:`difflib.get_close_matches`), or None."""
    close = difflib.get_close_matches(word, [str(c) for c in candidates], n=1, cutoff=0.6)
    return close[0] if close else None


_INVALID_CHOICE = re.compile(r"invalid choice: (?P<value>.+?) \(choose from (?P<choices>.*)\)$")
_UNRECOGNIZED = "unrecognized arguments: "


def _unquote(text: str) -> str:
    text = text.strip()
    return text[1:-1] if len(text) >= 2 and text[0] == text[-1] and text[0] in "'\"" else text


class Parser(argparse.ArgumentParser):
    """An :class:`argparse.ArgumentParser` whose errors add a "did you mean" for a misspelled
    subcommand or choice (``invalid choice``) and a misspelled option (``unrecognized arguments``).
    Subparsers are of this class too (argparse gives them the class of their parent)."""

    def error(self, message: str):
        super().error(message + self._hint(message))

    def _hint(self, message: str) -> str:
        m = _INVALID_CHOICE.search(message)
        if m:
            best = did_you_mean(_unquote(m["value"]), [_unquote(c) for c in m["choices"].split(", ")])
            return f"; did you mean {best!r}?" if best else ""
        if message.startswith(_UNRECOGNIZED):
            options = [o for o in self._option_string_actions if o.startswith("--")]
            pairs = [(w, did_you_mean(w.split("=", 1)[0], options))
                     for w in message[len(_UNRECOGNIZED):].split() if w.startswith("--")]
            hints = [f"{best} (for {w})" if len(pairs) > 1 else best for w, best in pairs if best]
            return f"; did you mean {', '.join(hints)}?" if hints else ""
        return ""


def build_parser(commands: Collection[str] | None = None) -> Parser:
    """The ``chatter-gym`` parser. ``commands``: the subcommands whose parser is built, by importing
    their module (None: all); the others are listed by name and help only, which is all that
    ``chatter-gym --help`` and a misspelled subcommand need. :func:`main` builds the one it runs, so
    a call imports its own subcommand's module and no other's."""
    p = Parser(prog="chatter-gym", description=DESCRIPTION, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True, metavar="COMMAND")
    p.commands = sub.choices  # name -> the subcommand's parser (its options, for main's "did you mean")
    p.built = set()  # the names whose own parser is built (the others are listed only)
    for cmd in SUBCOMMANDS:
        missing = missing_extra(cmd.extra)
        if missing:
            q = sub.add_parser(cmd.name, help=f"{cmd.help} (needs the '{cmd.extra}' extra)", add_help=False)
            q.set_defaults(func=_needs_extra(cmd, missing))
            p.built.add(cmd.name)
        elif commands is None or cmd.name in commands:
            getattr(importlib.import_module(cmd.module), cmd.adder)(sub)
            p.built.add(cmd.name)
        else:
            sub.add_parser(cmd.name, help=cmd.help, add_help=False)
    return p


def _command_word(argv: list[str]) -> set[str]:
    """The subcommand ``argv`` names: its first word that is not an option (the top-level parser has
    no option but ``--help``), as a set for :func:`build_parser` (empty: none named)."""
    return {next((a for a in argv if not a.startswith("-")), "")} & {c.name for c in SUBCOMMANDS}


def _needs_extra(cmd: Subcommand, missing: list[str]):
    def run(args) -> int:
        print(f"chatter-gym {cmd.name} needs the '{cmd.extra}' extra (missing: {', '.join(missing)}): "
              f"pip install 'chatter-gym[{cmd.extra}]'", file=sys.stderr)
        return 2

    run.needs_extra = True
    return run


def main(argv: list[str] | None = None) -> int:
    argv = sys.argv[1:] if argv is None else list(argv)
    parser = build_parser(_command_word(argv))
    args, rest = parser.parse_known_args(argv)
    if args.command not in parser.built:  # argparse chose another word than _command_word: build them all
        parser = build_parser()
        args, rest = parser.parse_known_args(argv)
    # the command line a run records (command.txt): main()'s own arguments, not the process's
    args.command_line = shlex.join(["chatter-gym", *argv])
    if getattr(args.func, "needs_extra", False):
        return args.func(args)
    if rest:  # the subcommand's parser: its usage, and its options for "did you mean"
        parser.commands[args.command].error(f"{_UNRECOGNIZED}{' '.join(rest)}")
    try:
        return int(args.func(args) or 0)
    except Exception as e:  # the one boundary: a user's failure is one line and exit 2, a bug a traceback
        if not isinstance(e, expected_errors()):
            raise
        print(f"chatter-gym {args.command}: error: {describe_error(e)}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: long runs return to Python between kernel calls
        print(f"chatter-gym {args.command}: interrupted (Ctrl-C); nothing was printed on stdout", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
