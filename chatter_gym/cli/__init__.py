"""The ``chatter-gym`` command: :mod:`~chatter_gym.cli.main` (the parser and its static list of
subcommands, each defined next to what it runs) and :mod:`~chatter_gym.cli.options` (the options
shared by the subcommands). :mod:`~chatter_gym.cli.main` imports only the standard library at
import time, so a subcommand module can use the shared options without importing the others."""

from .main import build_parser, main

__all__ = ["main", "build_parser"]
