"""The ``chatter-gym`` command, the top floor of the package: no library module imports it.

:mod:`~chatter_gym.cli.main` holds the parser and its static list of subcommands;
:mod:`~chatter_gym.cli.options` the options several subcommands share (loop, controller,
execution); one module per group of subcommands holds their parsers and what they run:
:mod:`~chatter_gym.cli.simulate`, :mod:`~chatter_gym.cli.hb` (``hb``, ``design``),
:mod:`~chatter_gym.cli.orbit`, :mod:`~chatter_gym.cli.reproduce`, :mod:`~chatter_gym.cli.sweep`,
:mod:`~chatter_gym.cli.evaluate` and :mod:`~chatter_gym.cli.rl` (``train``, ``compare``, ``demo``).
:mod:`~chatter_gym.cli.main` imports only the standard library at import time; each subcommand's
module is imported when the parser is built.
"""

from .main import build_parser, main

__all__ = ["main", "build_parser"]
