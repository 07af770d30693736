"""``sh-opt optimize``: deprecated alias of ``sh-opt solve`` (kept for one release).

Same arguments and output as ``sh-opt solve FILE...``; prints a deprecation warning on
stderr first.
"""

from __future__ import annotations

import argparse
import sys
from typing import Any

from . import solve as solve_cli

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> None:
    """Register ``optimize`` (the alias)."""
    solve_cli.add_parser(subparsers, name="optimize",
                         help_text="deprecated alias of 'solve' (Bayes-optimal policy)")
    subparsers.choices["optimize"].set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Warn, then run ``solve``."""
    print("sh-opt optimize: warning: 'optimize' is deprecated and will be removed in the next "
          "release; use 'sh-opt solve'", file=sys.stderr)
    return solve_cli.run(args)
