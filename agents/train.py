"""``python -m agents.train``: the ``chatter-gym train`` command as a script (see agents.training.train)."""

from __future__ import annotations

import sys

from .cli import build_train_parser


def main(argv: list[str] | None = None) -> int:
    args = build_train_parser().parse_args(argv)
    try:
        return int(args.func(args) or 0)
    except ValueError as e:  # bad input: a clear message, not a traceback
        print(f"python -m agents.train: error: {e}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
