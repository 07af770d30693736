"""``sh-opt bound``: a lower bound on the optimal expected cost of each hunt.

    sh-opt bound PATH... [--time-limit S] [--movement direct|walk] [--seed N] [--json]
                 [--out FILE]

Runs :func:`sh_opt.bound` on every instance file (a folder is searched for instance files)
and prints one line per instance: the bound, the method that gave it, whether it is
certified or sampled (then with its 95% interval), the status and the run time. ``--json``
prints one JSON object per instance per line (keys: instance, lower_bound, method, status,
sampled, ci95_low, ci95_high, n_samples, runtime_s, states_expanded, bounds); ``--out FILE``
writes those JSON lines to FILE (written whole at the end, never half). ``--time-limit`` is
per instance and bounds the whole call.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

__all__ = ["add_parser", "run"]


def _nonneg_float(text: str) -> float:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
    if not value >= 0:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number >= 0")
    return value


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "bound",
        help="lower bound on the optimal expected cost of each hunt",
        description="A lower bound on the optimal expected cost of each hunt: the tightest "
                    "of the methods that fit (certified, or sampled with a 95% interval).",
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help="instance files or folders")
    p.add_argument("--time-limit", type=_nonneg_float, default=60.0, metavar="S",
                   help="seconds per instance, the whole bound included (default 60)")
    p.add_argument("--movement", choices=("direct", "walk"), default="direct",
                   help="movement model (the optimum, so the bound, is the same under both)")
    p.add_argument("--seed", type=int, default=0,
                   help="seed of the sampled arrangements where a bound is sampled (default 0)")
    p.add_argument("--json", action="store_true", help="one JSON object per instance")
    p.add_argument("--out", metavar="FILE", help="also write the JSON lines to FILE")
    p.set_defaults(run=run)


def _files(paths: list[str]) -> list[Path]:
    from ..formats import formats

    exts = tuple(e for f in formats().values() for e in f.extensions)
    out: list[Path] = []
    for text in paths:
        path = Path(text)
        if path.is_dir():
            found = sorted(p for p in path.rglob("*") if p.is_file()
                           and p.name.lower().endswith(exts)
                           and not any(s.startswith(".") for s in p.relative_to(path).parts))
            if not found:
                raise FileNotFoundError(f"{text}: folder holds no instance file")
            out.extend(found)
        elif not path.exists():
            raise FileNotFoundError(f"{text}: no such file")
        else:
            out.append(path)
    return out


def _line(res) -> str:
    kind = (f"sampled, 95% CI [{res.ci95_low:.6g}, {res.ci95_high:.6g}]" if res.sampled
            else "certified")
    return (f"{res.instance}: lower bound {res.lower_bound:.6g} ({res.method}, {kind}), "
            f"status {res.status.value}, {res.runtime_s:.3g} s")


def run(args: argparse.Namespace) -> int:
    from .._io import atomic_write
    from ..exact.bound import bound
    from ..formats import read_instance
    from ._out import check_out

    files = _files(args.paths)
    check_out(args.out)  # a folder, or no folder to write in: refused before any bound
    lines = []
    for path in files:
        instance = read_instance(path)
        res = bound(instance, args.time_limit, movement=args.movement, seed=args.seed)
        rec = {**res.to_dict(), "path": path.as_posix()}
        lines.append(json.dumps(rec))
        print(lines[-1] if args.json else _line(res), flush=True)
    if args.out:
        atomic_write(args.out, "\n".join(lines) + "\n")
    return 0
