"""``sh-opt validate PATH...``: check instance files, one line per file.

Every file is read and validated (all are checked, whatever the first one gives); each gets one
line on stdout, ``PATH: OK (...)`` or the error (``PATH:LINE: field: what is wrong``). The
exit code is 0 if every file is valid, 2 otherwise.
"""

from __future__ import annotations

from typing import Any

from ..errors import ShOptError
from ..formats import read
from ..instance import Instance

__all__ = ["add_parser", "run", "check"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("validate", help="check instance files",
                              description=__doc__.split("\n\n", 1)[0].replace("``", ""))
    p.add_argument("paths", nargs="+", metavar="PATH", help="instance files")
    p.add_argument("--format", dest="fmt", default=None, metavar="FMT",
                   help="read every file in this format (default: from the extension)")
    p.set_defaults(run=run)


def check(path: str, fmt: str | None = None) -> tuple[bool, str]:
    """Validate one file; return ``(ok, line to print)``."""
    try:
        inst = read(path, fmt)
    except (ShOptError, OSError, ValueError) as exc:
        msg = str(exc) if not isinstance(exc, OSError) else exc.strerror or str(exc)
        return False, msg if msg.startswith(f"{path}:") else f"{path}: {msg}"
    if not isinstance(inst, Instance):  # e.g. a problem that needs options to become a hunt
        return True, f"{path}: OK ({type(inst).__name__})"
    return True, (f"{path}: OK ({inst.n_nodes} nodes, {inst.n_objects} objects, "
                  f"{inst.cost_kind} costs)")


def run(args: Any) -> int:
    bad = 0
    for path in args.paths:
        ok, line = check(path, args.fmt)
        bad += not ok
        print(line, flush=True)
    return 2 if bad else 0
