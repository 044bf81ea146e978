"""The ``chatter-gym`` command, the top floor of the package: no library module imports it.

:mod:`~chatter_gym.cli.main` holds the parser and its static list of subcommands;
:mod:`~chatter_gym.cli.options` the options several subcommands share (loop, controller,
execution); one module per group of subcommands holds their parsers and what they run:
:mod:`~chatter_gym.cli.simulate`, :mod:`~chatter_gym.cli.hb` (``hb``, ``design``),
:mod:`~chatter_gym.cli.orbit`, :mod:`~chatter_gym.cli.reproduce`, :mod:`~chatter_gym.cli.sweep`,
:mod:`~chatter_gym.cli.evaluate` and :mod:`~chatter_gym.cli.rl` (``train``, ``compare``, ``demo``).
:mod:`~chatter_gym.cli.main` imports only the standard library at import time; a subcommand's
module is imported when its parser is built (:func:`~chatter_gym.cli.main.main` builds only the one it
runs), and imports the library's heavy modules (numba, scipy) in the functions that run, not at module
level: ``chatter-gym --help``, ``chatter-gym COMMAND --help`` and an argument error load neither.
"""

from .main import build_parser, main

__all__ = ["main", "build_parser"]
