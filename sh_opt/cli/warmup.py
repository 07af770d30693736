"""``sh-opt warm-up``: compile and cache the numba kernels once, before any time limit counts.

A compilation cannot be interrupted, so the first solve after installing would overrun its time
limit by the compile time (minutes for every kernel on a fresh install, seconds once cached).
``make demo`` and ``make test`` run this command when they create the environment; after a
``pip install``, run it once. See :mod:`sh_opt.warmup`.
"""

from __future__ import annotations

import json
import sys
from typing import Any

__all__ = ["add_parser", "run"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("warm-up", help="compile and cache the kernels (once after "
                              "installing)", description=__doc__.split("\n\n", 1)[0]
                              .replace("``", ""))
    p.add_argument("--json", action="store_true", help="print the steps' seconds as JSON")
    p.set_defaults(run=run)


def run(args: Any) -> int:
    from ..warmup import warm_up

    def progress(line: str) -> None:
        if not args.json:
            print(line, file=sys.stderr, flush=True)

    report = warm_up(progress=progress)
    if args.json:
        print(json.dumps(report.to_dict(), indent=2))
    else:
        print(f"kernels compiled and cached in {report.runtime_s:.1f} s")
    return 0
