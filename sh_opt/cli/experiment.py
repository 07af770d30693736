"""``sh-opt experiment paper-sizes | paper-envs | robot-lab --out DIR [--quick]``.

Runs one of the paper's studies (:mod:`sh_opt.experiments`) and writes its result rows,
tables, PNG figures and ``summary.md`` into DIR; prints the summary. Exit codes as for
``batch``: 0 ok, 1 some instance or policy failed, 2 usage error, 130 interrupted (run the
same command again to resume).
"""

from __future__ import annotations

import argparse
import sys

__all__ = ["add_parser", "run"]


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``experiment``."""
    from ..experiments import EXPERIMENTS

    p = subparsers.add_parser(
        "experiment",
        help="reproduce the paper's studies (tables, figures, summary)",
        description="Reproduce one of the paper's studies with its parameters (--quick: small "
        "ones for CI); writes results*.parquet, tables/*.csv, figures/*.png and summary.md.",
    )
    p.add_argument("name", choices=sorted(EXPERIMENTS), help="the experiment")
    p.add_argument("--out", required=True, metavar="DIR", help="output folder")
    p.add_argument("--quick", action="store_true", help="small parameters (CI)")
    p.add_argument("--method", choices=("auto", "monte-carlo"), default="auto",
                   help="exact expected costs where they fit (default), or the paper's "
                   "simulated hunts")
    p.add_argument("--seed", type=int, default=0, help="base seed (default 0)")
    p.add_argument("--jobs", type=int, default=1, help="parallel workers (default 1)")
    p.add_argument("--executor", choices=("local", "dask"), default="local")
    p.add_argument("--scheduler", metavar="ADDRESS", help="Dask scheduler address")
    p.add_argument("--dqn", action="store_true",
                   help="paper-envs: also train the paper's DQN and DQN+Map on each environment "
                   "(extra sh_opt[dqn]; minutes per network with the paper's budget)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar on stderr")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    """Run ``experiment``; returns the exit code."""
    from pathlib import Path

    from ..batch.runner import BatchInterrupted
    from ..experiments import run as run_experiment

    out = Path(args.out)
    for part in (out, *out.parents):  # a file where the folder should be: say so, at once
        if part.exists() and not part.is_dir():
            raise NotADirectoryError(f"--out {args.out}: {part} is a file, not a folder")
    try:
        result = run_experiment(
            args.name, args.out, quick=args.quick, method=args.method, seed=args.seed,
            jobs=args.jobs, executor=args.executor, scheduler=args.scheduler,
            progress=not args.no_progress, dqn=args.dqn,
        )
    except BatchInterrupted as exc:
        print(f"sh-opt experiment: {exc}", file=sys.stderr)
        return 130
    print(result.summary.read_text(encoding="utf-8"))
    print(f"wrote {result.summary}, {_count(len(result.tables), 'table')}, "
          f"{_count(len(result.figures), 'figure')} in {result.wall_time_s:.1f} s")
    for msg in result.failures:
        print(f"sh-opt experiment: failed: {msg}", file=sys.stderr)
    return 1 if result.failures else 0


def _count(n: int, word: str) -> str:
    """``"1 figure"``, ``"0 figures"``, ``"2 figures"``."""
    return f"{n} {word}" if n == 1 else f"{n} {word}s"
