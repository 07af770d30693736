"""``sh-opt evaluate``: exact expected costs of policies on one instance.

    sh-opt evaluate PATH --policy NAME [--policy NAME ...] [--movement direct|walk]
                    [--method exact|monte-carlo|auto] [--max-states N] [--hunts N] [--seed S]
                    [--json]

The exact method follows every observation outcome with its posterior probability (no
sampling); it stops with an error when the enumeration is too big, and ``--method auto`` then
falls back to Monte-Carlo. ``--json`` prints a JSON array with one object per policy, with the
keys of ``simulate --json`` (``method`` is "exact", ``n_hunts`` null and the interval collapses
to the value).
"""

from __future__ import annotations

import argparse
import json
from typing import Any

import pandas as pd

from ..exact.evaluate import MAX_STATES, METHODS, Evaluation, evaluate
from ..formats import read_instance
from .simulate import _clean, _positive, add_common_options, format_table, policy_names

__all__ = ["add_parser", "run", "records", "human_report", "exact_columns"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="exact expected costs of policies on one instance",
        description=__doc__.split("\n\n", 1)[0],
    )
    p.add_argument("path", metavar="PATH", help="instance file")
    add_common_options(p, hunts=10_000)
    p.add_argument("--method", choices=METHODS, default="exact",
                   help="exact (default), monte-carlo, or auto (exact if it fits)")
    p.add_argument("--max-states", type=_positive, default=MAX_STATES, metavar="N",
                   help=f"limit of the exact enumeration (default {MAX_STATES})")
    p.set_defaults(run=run)


def records(evaluations: list[Evaluation], seed: int | None) -> list[dict[str, Any]]:
    """One JSON-ready dict per policy (the keys of ``simulate --json``, plus exact details)."""
    out = []
    for ev in evaluations:
        rec = ev.to_dict()
        rec["seed"] = seed if ev.method == "monte-carlo" else None
        out.append({k: _clean(v) if not isinstance(v, dict) else v for k, v in rec.items()})
    return out


def human_report(evaluations: list[Evaluation]) -> str:
    """A table: one row per policy."""
    table = pd.DataFrame(
        {
            "policy": [e.policy for e in evaluations],
            "method": [e.method for e in evaluations],
            "expected cost": [e.expected_cost for e in evaluations],
            "std": [e.std for e in evaluations],
            "95% CI low": [e.ci95_low for e in evaluations],
            "95% CI high": [e.ci95_high for e in evaluations],
            "states": [e.n_states if e.n_states is not None else e.n_hunts for e in evaluations],
            "time s": [e.runtime_s for e in evaluations],
        }
    )
    first = evaluations[0]
    head = f"instance {first.instance!r}, movement {first.movement!r}"
    note = "states: belief states (arrangements for clairvoyant bounds; hunts for Monte-Carlo)"
    return "\n".join([head, "", format_table(table, "{:.4f}"), "", note])


def run(args: argparse.Namespace) -> int:
    instance = read_instance(args.path)
    evaluations = [
        evaluate(
            instance,
            name,
            args.movement,
            method=args.method,
            max_states=args.max_states,
            n_hunts=args.hunts,
            seed=args.seed,
        )
        for name in policy_names(args.policy)
    ]
    if args.json:
        print(json.dumps(records(evaluations, args.seed), indent=2))
    else:
        print(human_report(evaluations))
    return 0


def exact_columns(instance: Any, policies: list[str], args: argparse.Namespace) -> pd.DataFrame:
    """Demo-table builder (``sh-opt demo``): exact expected cost and std per policy.

    A policy whose exact evaluation does not fit (too many states) shows ``NaN``.
    """
    from ..errors import PolicyError
    from ..exact.evaluate import EnumerationTooLarge

    mean, std = {}, {}
    for name in policies:
        try:
            ev = evaluate(instance, name, args.movement)
        except (EnumerationTooLarge, PolicyError):
            mean[name] = std[name] = float("nan")
            continue
        mean[name], std[name] = ev.expected_cost, ev.std
    return pd.DataFrame({"exact mean": pd.Series(mean), "exact std": pd.Series(std)})
