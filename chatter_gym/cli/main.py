"""The ``chatter-gym`` command: one subcommand per task, each defined next to what it runs.

The subcommands are a static table (:data:`SUBCOMMANDS`). Those that need an optional extra are
listed whether or not it is installed: without it they say which extra to install instead of
disappearing into argparse's "invalid choice".
"""

from __future__ import annotations

import argparse
import importlib
import importlib.util
import sys
from dataclasses import dataclass

__all__ = ["main", "build_parser", "SUBCOMMANDS", "EXTRAS", "Subcommand"]

#: The import names each optional extra of pyproject.toml provides.
EXTRAS = {"rl": ("stable_baselines3", "torch", "yaml"), "ray": ("yaml", "tqdm")}


@dataclass(frozen=True)
class Subcommand:
    """A subcommand: ``module.adder(subparsers)`` adds its parser; ``extra`` is the optional
    dependency group it needs (None: core)."""

    name: str
    module: str
    adder: str
    help: str
    extra: str | None = None


SUBCOMMANDS = (
    Subcommand("simulate", "chatter_gym.sim.cli", "add_simulate_parser", "measure chattering in simulation"),
    Subcommand("hb", "chatter_gym.hb.cli", "add_hb_parser", "harmonic-balance prediction"),
    Subcommand("design", "chatter_gym.hb.cli", "add_design_parser", "HB-optimal STA gains"),
    Subcommand("orbit", "chatter_gym.cli.orbit", "add_orbit_parser",
               "exact periodic orbit, Floquet multipliers, continuation, Lyapunov exponent"),
    Subcommand("reproduce", "chatter_gym.reproduce.cli", "add_reproduce_parser", "both papers' tables"),
    Subcommand("sweep", "chatter_gym.sweep.cli", "add_sweep_parser", "grid of loops x controllers into a resumable table",
               extra="ray"),
    Subcommand("evaluate", "baselines.cli", "add_evaluate_parser", "score baselines and saved models"),
    Subcommand("train", "agents.cli", "add_train_parser", "train PPO gain scheduling", extra="rl"),
    Subcommand("compare", "agents.cli", "add_compare_parser", "compare a trained model with the baselines",
               extra="rl"),
    Subcommand("demo", "agents.cli", "add_demo_parser", "train, then compare (the main job)", extra="rl"),
)


def missing_extra(extra: str | None) -> list[str]:
    """The import names of ``extra`` that are not installed (empty for core subcommands)."""
    return [m for m in EXTRAS.get(extra, ()) if importlib.util.find_spec(m) is None] if extra else []


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="chatter-gym", description=sys.modules["chatter_gym"].__doc__,
                                formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = p.add_subparsers(dest="command", required=True)
    for cmd in SUBCOMMANDS:
        missing = missing_extra(cmd.extra)
        if missing:
            q = sub.add_parser(cmd.name, help=f"{cmd.help} (needs the '{cmd.extra}' extra)", add_help=False)
            q.set_defaults(func=_needs_extra(cmd, missing))
        else:
            getattr(importlib.import_module(cmd.module), cmd.adder)(sub)
    return p


def _needs_extra(cmd: Subcommand, missing: list[str]):
    def run(args) -> int:
        print(f"chatter-gym {cmd.name} needs the '{cmd.extra}' extra (missing: {', '.join(missing)}): "
              f"pip install 'chatter-gym[{cmd.extra}]'", file=sys.stderr)
        return 2

    run.needs_extra = True
    return run


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    args, rest = parser.parse_known_args(argv)
    if getattr(args.func, "needs_extra", False):
        return args.func(args)
    if rest:
        parser.error(f"unrecognized arguments: {' '.join(rest)}")
    try:
        return int(args.func(args) or 0)
    except ValueError as e:  # bad input: a clear message, not a traceback
        print(f"chatter-gym {args.command}: error: {e}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:  # Ctrl-C: long runs return to Python between kernel calls
        print(f"chatter-gym {args.command}: interrupted (Ctrl-C); nothing was printed on stdout", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
