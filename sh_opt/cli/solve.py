"""``sh-opt solve PATH... --policy NAME... --out results.parquet``: batch solving.

Exit codes: 0 every input and policy succeeded; 1 some input files could not be read (they
were skipped, the rest completed) or some policy failed on some instance (rows with status
``failed``); 2 usage error (unknown policy, bad option, results file made with other
settings); 130 interrupted (what had finished is stored: run the same command to resume).
"""

from __future__ import annotations

import argparse
import json
import sys

__all__ = ["add_parser", "run", "EXIT_FAILED"]

EXIT_FAILED = 1


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``solve``."""
    from ..batch.task import MAX_STATES
    p = subparsers.add_parser(
        "solve",
        help="evaluate policies on many instance files (resumable, parallel)",
        description=(
            "Evaluate every policy on every instance: exact expected cost where the "
            "enumeration fits (else Monte-Carlo with a 95% CI), lower bound, optimum, gaps, "
            "times. Results are written as they finish; rerun the same command to resume. "
            "Exit codes: 0 ok, 1 some inputs or policies failed, 2 usage error."
        ),
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help="instance files, folders or globs")
    p.add_argument("--policy", action="append", metavar="NAME",
                   help="policy name (repeatable; 'all' = every registered policy; default all)")
    p.add_argument("--out", metavar="FILE", help="results file, .parquet or .csv")
    p.add_argument("--hunts", type=int, default=1000, help="Monte-Carlo hunts per instance")
    p.add_argument("--method", choices=("exact", "monte-carlo", "auto"), default="auto",
                   help="how expected costs are computed (default auto: exact where it fits)")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--movement", choices=("direct", "walk"), default="direct")
    p.add_argument("--jobs", type=int, default=1, help="parallel workers (default 1)")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address")
    p.add_argument("--time-limit", type=float, default=60.0, metavar="S",
                   help="exact solver time limit per instance in seconds (default 60)")
    p.add_argument("--max-states", type=int, default=MAX_STATES,
                   help="belief-state limit of one exact evaluation (default %(default)s; "
                   "beyond it, auto simulates)")
    p.add_argument("--json", action="store_true", help="print the rows as a JSON array")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=run)


def _table(frame) -> str:
    cols = ["instance", "policy", "method", "expected_cost", "ci95_low", "ci95_high",
            "lower_bound", "gap_to_lower_bound", "ratio_to_offline", "status"]
    if frame.empty:
        return "(no rows)"
    if len(frame) > 60:  # one line per policy instead of one per row
        summary = frame.groupby("policy", sort=False).agg(
            instances=("instance", "nunique"),
            mean_cost=("expected_cost", "mean"),
            mean_ratio_to_offline=("ratio_to_offline", "mean"),
            mean_gap_to_lower_bound=("gap_to_lower_bound", "mean"),
            failed=("status", lambda s: int((s == "failed").sum())),
        )
        return summary.to_string(float_format=lambda x: f"{x:.4g}")
    return frame[cols].to_string(index=False, float_format=lambda x: f"{x:.4g}")


def run(args: argparse.Namespace) -> int:
    """Run ``solve``; returns the exit code."""
    from ..batch.runner import run_batch
    from .simulate import _clean

    result = run_batch(
        args.paths,
        args.policy or ["all"],
        method=args.method,
        hunts=args.hunts,
        seed=args.seed,
        movement=args.movement,
        time_limit=args.time_limit,
        max_states=args.max_states,
        jobs=args.jobs,
        executor=args.executor,
        scheduler=args.scheduler,
        out=args.out,
        progress=not args.no_progress,
    )
    for msg in result.failures:
        print(f"sh-opt solve: failed: {msg}", file=sys.stderr)
    if result.n_resumed:
        print(f"sh-opt solve: {result.n_resumed} rows were already in {args.out}; "
              f"computed {result.n_tasks} instance(s)", file=sys.stderr)
    if args.json:
        records = [{k: _clean(v) for k, v in r.items()} for r in result.frame.to_dict("records")]
        print(json.dumps(records, indent=2))
    else:
        print(_table(result.frame))
        if args.out:
            print(f"{len(result.frame)} rows in {args.out}")
    return EXIT_FAILED if result.failures else 0
