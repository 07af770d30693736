"""``sh-opt evaluate``: exact expected costs of policies on one instance.

    sh-opt evaluate PATH --policy NAME [--policy NAME ...] [--movement direct|walk]
                    [--method exact|monte-carlo|auto] [--max-states N] [--max-memory SIZE]
                    [--max-arrangements N] [--hunts N] [--seed S] [--json] [--out FILE]

The exact method follows every observation outcome with its posterior probability (no
sampling); it refuses an enumeration that is too big (estimated before it starts, or met on
the way: states, arrangements or memory), and ``--method auto`` then falls back to
Monte-Carlo. ``--json`` prints a JSON array with one object per policy, with the keys of
``simulate --json`` (``method`` is "exact", ``n_hunts`` null and the interval collapses to the
value; ``path`` is the file as given); ``--out FILE`` also writes it, atomically: JSON for
``*.json``, Parquet for ``*.parquet``, else CSV (one row per policy, without the
distribution; ``simulate --out`` chooses the same way). A policy that cannot
run is skipped as in ``simulate`` (stderr, exit 1). ``--hunts`` is for the Monte-Carlo method
(``auto``'s fallback included); with ``--method exact`` it is refused (exit 2), not ignored.
"""

from __future__ import annotations

import argparse
import io
import json
from pathlib import Path
from typing import Any

import pandas as pd

from .._io import atomic_write
from ..defaults import MAX_ARRANGEMENTS, MAX_MEMORY, MAX_STATES, N_HUNTS
from ..errors import PolicyError
from ..exact.evaluate import METHODS, Evaluation, evaluate
from ..formats import read_instance
from ..limits import check_hunts, format_bytes, parse_bytes
from ..simulate import ROW_BYTES, SKIPPED
from ._out import check_out
from .simulate import (
    _clean,
    _positive,
    add_common_options,
    cli_reason,
    format_table,
    policy_names,
    report_skipped,
)

__all__ = ["add_parser", "run", "records", "human_report", "exact_columns", "write_records"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "evaluate",
        help="exact expected costs of policies on one instance",
        description=__doc__.split("\n\n", 1)[0],
    )
    p.add_argument("path", metavar="PATH", help="instance file")
    add_common_options(p)
    p.add_argument("--method", choices=METHODS, default="exact",
                   help="exact (default), monte-carlo, or auto (exact if it fits)")
    p.add_argument("--max-states", type=_positive, default=MAX_STATES, metavar="N",
                   help=f"belief-state limit of the exact enumeration (default {MAX_STATES})")
    p.add_argument("--max-arrangements", type=_positive, default=MAX_ARRANGEMENTS, metavar="N",
                   help="arrangement limit of a clairvoyant bound's exact expectation "
                        f"(default {MAX_ARRANGEMENTS})")
    p.add_argument("--max-memory", type=_size, default=MAX_MEMORY, metavar="SIZE",
                   help="memory budget of the exact enumeration, e.g. 2G or 500M (default "
                        f"{format_bytes(MAX_MEMORY)})")
    p.add_argument("--out", metavar="FILE", default=None,
                   help="also write the records: JSON if FILE ends in .json, Parquet if "
                        "in .parquet, else CSV")
    # None = not given (N_HUNTS applies): with --method exact no hunt is simulated, so a
    # given --hunts is refused rather than ignored (--seed still seeds the policies)
    p.set_defaults(run=run, hunts=None)


def _size(text: str) -> int:
    try:
        return parse_bytes(text)
    except ValueError as exc:
        raise argparse.ArgumentTypeError(str(exc)) from None


def records(evaluations: list[Evaluation], seed: int | None,
            path: str | None = None) -> list[dict[str, Any]]:
    """One JSON-ready dict per policy (the keys of ``simulate --json``, plus exact details);
    given, ``path`` is the input file as given (POSIX form)."""
    out = []
    for ev in evaluations:
        rec = ev.to_dict()
        if path is not None:
            rec["path"] = Path(path).as_posix()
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


def write_records(recs: list[dict[str, Any]], path: str) -> None:
    """Write the records atomically: JSON for ``*.json``, else one row per policy without
    the distribution, Parquet for ``*.parquet`` and CSV otherwise."""
    if path.lower().endswith(".json"):
        atomic_write(path, json.dumps(recs, indent=2) + "\n")
        return
    flat = pd.DataFrame([{k: v for k, v in r.items() if k != "distribution"} for r in recs])
    if path.lower().endswith(".parquet"):
        buf = io.BytesIO()
        flat.to_parquet(buf, index=False)
        atomic_write(path, buf.getvalue())
    else:
        atomic_write(path, flat.to_csv(index=False))


def run(args: argparse.Namespace) -> int:
    names = policy_names(args.policy)
    check_out(args.out)
    instance = read_instance(args.path)
    if args.method == "exact" and args.hunts is not None:
        raise ValueError(f"--hunts {args.hunts} and --method exact do not go together: the "
                         "exact method simulates no hunt (--method auto or monte-carlo does)")
    n_hunts = N_HUNTS if args.hunts is None else args.hunts
    check_hunts(n_hunts, 8 * instance.n_objects + 300 + ROW_BYTES)  # at once, any method
    evaluations, skipped = [], {}
    for name in names:
        try:
            evaluations.append(evaluate(
                instance, name, args.movement, method=args.method,
                max_states=args.max_states, max_arrangements=args.max_arrangements,
                max_memory=args.max_memory, n_hunts=n_hunts, seed=args.seed,
            ))
        except SKIPPED as exc:
            reason = cli_reason(name, exc.for_cli() if hasattr(exc, "for_cli") else str(exc),
                                "evaluate")
            if len(names) == 1:  # the one policy asked for: an error (exit 2), not a skip
                if isinstance(exc, PolicyError) and reason != str(exc):
                    raise PolicyError(reason) from None
                raise
            skipped[name] = reason
    report_skipped(skipped)
    if not evaluations:
        return 2
    recs = records(evaluations, args.seed, args.path)
    if args.out:
        write_records(recs, args.out)
    if args.json:
        print(json.dumps(recs, indent=2))
    else:
        print(human_report(evaluations))
    return 1 if skipped else 0


def exact_columns(instance: Any, policies: list[str], args: argparse.Namespace) -> pd.DataFrame:
    """Demo-table builder (``sh-opt demo``): exact expected cost and std per policy, as the
    columns ``exact_expected_cost`` and ``exact_std`` (printed "exact mean", "exact std").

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
    return pd.DataFrame({"exact_expected_cost": pd.Series(mean), "exact_std": pd.Series(std)})
