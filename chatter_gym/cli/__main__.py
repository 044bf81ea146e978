"""``python -m chatter_gym.cli``: the ``chatter-gym`` command."""

import sys

from .main import main

sys.exit(main())
