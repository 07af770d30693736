"""The ``sh-opt`` command line: a thin shell over the library.

Each sub-command lives in its own module of this package with two functions,
``add_parser(subparsers)`` and ``run(args) -> int``, and is listed in :data:`COMMANDS`.
Errors that are the user's (bad input, unknown names) print one message on stderr and exit
with code 2, with no traceback.
"""

from __future__ import annotations

import argparse
import importlib
import sys
from collections.abc import Sequence

from ..errors import ShOptError

__all__ = ["main", "COMMANDS", "EXIT_USAGE"]

EXIT_USAGE = 2

#: Sub-command modules, in the order ``sh-opt --help`` lists them.
COMMANDS: list[str] = [
    "simulate", "evaluate", "demo", "solve", "batch", "bound", "experiment", "validate", "info",
    "generate", "convert", "tpp", "optimize", "serve", "token", "user", "robot", "warmup",
]


class _Parser(argparse.ArgumentParser):
    def error(self, message: str) -> None:  # argparse's own usage errors also exit with 2
        self.print_usage(sys.stderr)
        self.exit(EXIT_USAGE, f"sh-opt: error: {message}\n")


def build_parser() -> argparse.ArgumentParser:
    """The argument parser with every sub-command."""
    from .. import __version__

    parser = _Parser(prog="sh-opt", description="Operations research for the robot scavenger hunt.")
    parser.add_argument("--version", action="version", version=f"sh-opt {__version__}")
    sub = parser.add_subparsers(dest="command", required=True, parser_class=_Parser)
    for name in COMMANDS:
        importlib.import_module(f"{__name__}.{name}").add_parser(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of ``sh-opt``; returns the exit code."""
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return int(args.run(args) or 0)
    except BrokenPipeError:  # output piped into `head` and closed: not an error of ours
        sys.stderr.close()
        return 0
    except (ShOptError, OSError, KeyError, ValueError) as exc:
        msg = exc.args[0] if isinstance(exc, KeyError) and exc.args else exc
        if hasattr(exc, "for_cli"):  # sh_opt.limits.LimitError: CLI flags, not keywords
            msg = exc.for_cli()
        print(f"sh-opt: error: {msg}", file=sys.stderr)
        return EXIT_USAGE
    except KeyboardInterrupt:
        print("sh-opt: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
