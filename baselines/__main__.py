"""``python -m baselines``: the ``chatter-gym evaluate`` subcommand on its own."""

import sys

from .cli import main

sys.exit(main())
