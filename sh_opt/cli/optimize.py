"""``sh-opt optimize``: the Bayes-optimal policy of one instance, with certified bounds.

    sh-opt optimize PATH [--time-limit S] [--max-states N] [--movement direct|walk] [--json]

Prints the status (optimal, or the limit reached), the optimal expected cost (the exact value
of the returned policy), the certified lower bound and gap, the states expanded, the solver's
peak memory and the run time. ``--json`` prints one JSON object with these keys.
"""

from __future__ import annotations

import argparse
import json
from typing import Any

from ..exact.solve import SolveResult, solve
from ..formats import read_instance

__all__ = ["add_parser", "run", "record"]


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


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "optimize",
        help="Bayes-optimal policy of one instance, with certified bounds",
        description=__doc__.split("\n\n", 1)[0],
    )
    p.add_argument("path", metavar="PATH", help="instance file")
    p.add_argument("--time-limit", type=_nonneg(float), default=None, metavar="S",
                   help="wall-time limit in seconds (default: none)")
    p.add_argument("--max-states", type=_nonneg(int), default=None, metavar="N",
                   help="limit on the state expansions (default: none)")
    p.add_argument("--movement", choices=("direct", "walk"), default="direct",
                   help="movement model (the optimum is the same under both)")
    p.add_argument("--json", action="store_true", help="print one JSON object")
    p.set_defaults(run=run)


def record(instance_name: str, res: SolveResult, movement: str) -> dict[str, Any]:
    """The JSON-ready summary of a solve."""
    return {
        "instance": instance_name,
        "policy": "optimal",
        "method": "exact",
        "movement": movement,
        "status": res.status.value,
        "expected_cost": res.value,
        "lower_bound": res.lower_bound,
        "gap": res.gap,
        "incumbent": res.incumbent,
        "states_expanded": res.states_expanded,
        "states_stored": res.states_stored,
        "peak_memory_bytes": res.peak_memory_bytes,
        "runtime_s": res.runtime_s,
    }


def run(args: argparse.Namespace) -> int:
    instance = read_instance(args.path)
    res = solve(instance, args.time_limit, max_states=args.max_states, movement=args.movement)
    rec = record(instance.name, res, args.movement)
    if args.json:
        print(json.dumps(rec))
        return 0
    width = max(len(k) for k in rec)
    for key, value in rec.items():
        text = f"{value:.6g}" if isinstance(value, float) else str(value)
        print(f"{key.replace('_', ' '):<{width}}  {text}")
    return 0
