"""The ``chatter-gym`` command: one subcommand per task, each defined next to what it runs."""

from __future__ import annotations

import argparse
import sys

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    from .hb.cli import add_design_parser, add_hb_parser
    from .reproduce.cli import add_reproduce_parser
    from .sim_cli import add_simulate_parser

    p = argparse.ArgumentParser(prog="chatter-gym", description=__import__("chatter_gym").__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    add_simulate_parser(sub)
    add_hb_parser(sub)
    add_design_parser(sub)
    add_reproduce_parser(sub)
    for name, module in (("evaluate", "baselines.cli"), ("train", "agents.cli"), ("compare", "agents.cli"),
                         ("demo", "agents.cli")):
        _add_optional(sub, name, module)
    return p


def _add_optional(sub, name: str, module: str) -> None:
    """Subcommands whose code lives outside the core package (baselines/, agents/)."""
    try:
        mod = __import__(module, fromlist=["add_parser"])
    except ImportError:
        return
    adder = getattr(mod, f"add_{name}_parser", None)
    if adder is not None:
        adder(sub)


def main(argv: list[str] | None = None) -> int:
    args = build_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as e:  # bad input: a clear message, not a traceback
        print(f"chatter-gym {args.command}: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
