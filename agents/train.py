"""``python -m agents.train``: the ``chatter-gym train`` command as a script (see agents.training.train)."""

from __future__ import annotations

import sys

from .cli import build_train_parser


def main(argv: list[str] | None = None) -> int:
    args = build_train_parser().parse_args(argv)
    return int(args.func(args) or 0)


if __name__ == "__main__":
    sys.exit(main())
