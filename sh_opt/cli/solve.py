"""``sh-opt solve FILE...``: the Bayes-optimal policy of an instance, with certified bounds.

    sh-opt solve FILE... [--time-limit S] [--max-states N] [--movement direct|walk] [--json]
                         [--out RESULT.json] [--save-policy POLICY.npz]

Prints, per file, the status (optimal, or the limit reached), the optimal expected cost (the
exact value of the returned policy), the certified lower bound and gap, the states expanded,
the solver's peak memory and the run time. ``--json`` prints one JSON object with these keys
and ``path``, the file as given (a JSON array for several files); ``--out FILE`` writes the
same JSON to FILE, atomically.

Batch solving is ``sh-opt batch``. Given a batch option (``--policy``, ``--jobs``,
``--executor``, ``--method``, ``--hunts`` ...), a folder, a glob or an ``--out`` ending in
``.parquet``/``.csv``, ``sh-opt solve`` still runs the batch, with a deprecation warning: that
spelling is kept for one release.

Exit codes: 0 solved (at optimality or at a limit, with its bound), 2 usage error or an
unreadable file.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from . import batch as batch_cli

__all__ = ["add_parser", "run", "record", "is_batch_call"]


def _nonneg(cast):
    def parse(text: str):
        try:
            value = cast(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"{text!r} is not a number") from None
        if value < 0:
            raise argparse.ArgumentTypeError(f"{text!r} is negative")
        return value

    return parse


def add_parser(subparsers: Any, name: str = "solve", help_text: str | None = None) -> None:
    """Register ``solve`` (or its alias ``name``)."""
    p = subparsers.add_parser(
        name,
        help=help_text or "Bayes-optimal policy of one instance, with certified bounds",
        description="The Bayes-optimal policy of each instance file, with certified bounds: "
        "status, expected cost, lower bound, gap, states, memory, run time. Batch solving of "
        "many instances and policies is 'sh-opt batch'.",
    )
    p.add_argument("paths", nargs="+", metavar="FILE", help="instance file(s)")
    p.add_argument("--time-limit", type=_nonneg(float), default=None, metavar="S",
                   help="wall-time limit in seconds (default: none)")
    p.add_argument("--max-states", type=_nonneg(int), default=None, metavar="N",
                   help="limit on the state expansions (default: none)")
    p.add_argument("--max-memory", type=_nonneg(batch_cli.parse_size), default=None, metavar="SIZE",
                   help="memory budget of the search and its exact sub-hunt tables, e.g. 8G "
                   "(default: 4G; 0 = no limit); a larger budget lets 10 x 3 hunts use "
                   "6-object tables")
    p.add_argument("--movement", choices=("direct", "walk"), default="direct",
                   help="movement model (the optimum is the same under both)")
    p.add_argument("--json", action="store_true", help="print one JSON object per file")
    p.add_argument("--out", metavar="FILE", help="write the JSON result to FILE (atomically)")
    p.add_argument("--save-policy", metavar="FILE",
                   help="save the policy found (.npz; sh_opt.start(instance, Path(FILE)) "
                   "drives a hunt with it)")
    batch_cli.add_arguments(p, hidden=True)  # the deprecated batch spelling
    p.set_defaults(run=run, prog=f"sh-opt {name}")


def record(instance_name: str, res: Any, movement: str,
           path: str | Path | None = None) -> dict[str, Any]:
    """The JSON-ready summary of a solve: :meth:`SolveResult.to_dict` with the movement and,
    given, ``path``: the input file as given on the command line (POSIX form), the key every
    file-reading command's JSON names its file by (``formulations/vocabulary.md``)."""
    rec = {**res.to_dict(), "instance": instance_name}
    if path is not None:
        rec["path"] = Path(path).as_posix()
    return {**rec, "movement": movement}


def is_batch_call(args: argparse.Namespace) -> str | None:
    """Why ``args`` are the deprecated batch spelling (the first reason), or ``None``."""
    defaults = {"task_time_limit": 3600.0}
    for opt in batch_cli.BATCH_ONLY:
        value = getattr(args, opt, None)
        if value not in (None, False, defaults.get(opt)):
            return f"--{opt.replace('_', '-')}"
    if args.out and Path(args.out).suffix.lower() in (".parquet", ".csv"):
        return f"--out {args.out}"
    for path in args.paths:
        if any(ch in path for ch in "*?[") or Path(path).is_dir():
            return f"the folder or glob {path}"
    return None


def _as_batch(args: argparse.Namespace, reason: str) -> int:
    prog = getattr(args, "prog", "sh-opt solve")
    print(f"{prog}: warning: batch solving with {prog} ({reason}) is deprecated and will be "
          "removed in the next release; use sh-opt batch with the same arguments",
          file=sys.stderr)
    if args.time_limit is None:
        args.time_limit = 60.0  # the batch's default
    elif args.time_limit == 0:
        args.time_limit = None
    return batch_cli.run(args, prog=prog)


def run(args: argparse.Namespace) -> int:
    """Run ``solve``; returns the exit code."""
    from .._io import atomic_write
    from ..exact.solve import solve
    from ..formats import read_instance
    from ._out import check_out

    reason = is_batch_call(args)
    if reason is not None:
        return _as_batch(args, reason)
    save = getattr(args, "save_policy", None)
    if save and len(args.paths) > 1:
        raise ValueError("--save-policy takes one instance file, not several")
    check_out(args.out, save)
    records = []
    for path in args.paths:
        instance = read_instance(path)
        memory = {} if args.max_memory is None else {
            "max_memory_bytes": args.max_memory or None}
        res = solve(instance, args.time_limit, max_states=args.max_states,
                    movement=args.movement, **memory)
        records.append(record(instance.name, res, args.movement, path))
        if save:
            res.policy.save(save)
    payload = records[0] if len(records) == 1 else records
    text = json.dumps(payload, indent=None if len(records) == 1 else 2)
    if args.out:
        atomic_write(args.out, text + "\n")
    if args.json:
        print(text)
        return 0
    for rec in records:
        width = max(len(k) for k in rec)
        for key, value in rec.items():
            shown = f"{value:.6g}" if isinstance(value, float) else str(value)
            print(f"{key.replace('_', ' '):<{width}}  {shown}")
        if len(records) > 1:
            print()
    if args.out:
        print(f"wrote {args.out}")
    return 0
