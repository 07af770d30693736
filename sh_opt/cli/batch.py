"""``sh-opt batch PATH... --policy NAME... --out results.parquet``: batch solving.

Every policy on every instance, one row each (the schema of :mod:`sh_opt.batch.schema`),
written as tasks finish; rerun the same command to resume. Each instance runs in a worker
process under a memory and a time limit (``--task-memory``, ``--task-time-limit``), so one
instance or policy that fails, or a worker that dies, costs only its own rows.

Exit codes: 0 every input and policy succeeded (a policy that does not fit an instance is
*skipped*, reported, and is no failure); 1 some input files could not be read (they were
skipped, the rest completed) or some policy or task failed (rows with status ``failed``);
2 usage error (unknown policy, bad option, results file made with other settings, damaged
journal, read-only output, an ``--out`` whose folder does not exist, or no argument names any
instance file: then nothing is written);
130 interrupted (what had finished is stored: run the same
command to resume).

As with every command, ``--out`` must be in a folder that exists (``mkdir`` a fresh one
first): the batch resumes by being run again with the same ``--out``, so a mistyped folder
that were created would silently start the whole run afresh beside the results it meant to
resume (with its own ``.run.json`` and journal) instead of saying so.
"""

from __future__ import annotations

import argparse
import ast
import json
import re
import sys
from typing import Any

__all__ = ["add_parser", "add_arguments", "run", "EXIT_FAILED", "parse_size", "BATCH_ONLY"]

EXIT_FAILED = 1
#: Options only the batch has (``sh-opt solve`` given one of them runs the batch, deprecated).
BATCH_ONLY = ("policy", "jobs", "executor", "scheduler", "method", "hunts", "seed", "bound",
              "no_bound", "task_memory", "task_time_limit", "force_jobs", "restart",
              "policy_param", "no_progress")


def parse_size(text: str) -> int:
    """``"8G"``, ``"512M"``, ``"0"`` (no limit) or a number of bytes -> bytes."""
    units = {"k": 1 << 10, "m": 1 << 20, "g": 1 << 30, "t": 1 << 40}
    t = text.strip().lower().removesuffix("ib").removesuffix("b")
    try:
        if t and t[-1] in units:
            return int(float(t[:-1]) * units[t[-1]])
        return int(t)
    except ValueError:
        raise argparse.ArgumentTypeError(
            f"{text!r} is not a size (bytes, or a number with K, M, G or T)") from None


def _positive_seconds(text: str) -> float | None:
    try:
        value = float(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{text!r} is not a number of seconds") from None
    if value == 0:
        return None
    if not value > 0:
        raise argparse.ArgumentTypeError(f"{text!r} is negative")
    return value


def _policy_param(text: str) -> tuple[str, str, Any]:
    name, sep, rest = text.partition(".")
    key, eq, value = rest.partition("=")
    if not (sep and eq and name and key):
        raise argparse.ArgumentTypeError(
            f"{text!r} is not NAME.KEY=VALUE (e.g. bayes-open-loop.max_nodes=24)")
    try:
        parsed = ast.literal_eval(value)
    except (ValueError, SyntaxError):
        parsed = value  # a plain word: a string setting
    return name, key, parsed


def add_arguments(p: argparse.ArgumentParser, *, hidden: bool = False) -> None:
    """The batch's own options (``hidden``: not in the help, for the deprecated spelling)."""
    from ..batch.config import MAX_HUNTS
    from ..defaults import N_HUNTS

    def h(text: str) -> str:
        return argparse.SUPPRESS if hidden else text

    p.add_argument("--policy", action="append", metavar="NAME",
                   help=h("policy name (repeatable; 'all' = every registered policy; "
                          "default all)"))
    p.add_argument("--policy-param", action="append", type=_policy_param, metavar="NAME.KEY=V",
                   help=h("a policy setting, e.g. bayes-open-loop.max_nodes=24 (repeatable)"))
    p.add_argument("--hunts", type=int, default=None,
                   help=h(f"Monte-Carlo hunts per instance (default {N_HUNTS:,}, "
                          f"at most {MAX_HUNTS:,})"))
    p.add_argument("--method", choices=("exact", "monte-carlo", "auto"), default=None,
                   help=h("how expected costs are computed (default auto: exact where it fits)"))
    p.add_argument("--seed", type=int, default=None, help=h("base seed (default 0)"))
    p.add_argument("--bound", choices=("best", "offline", "none"), default=None,
                   help=h("lower bounds to compute: best (offline and the stand-alone bound, "
                          "the larger kept; default), offline, none"))
    p.add_argument("--no-bound", action="store_true", help=h("same as --bound none"))
    p.add_argument("--jobs", type=int, default=None,
                   help=h("parallel workers (default 1; at most the cores available)"))
    p.add_argument("--force-jobs", action="store_true",
                   help=h("allow more --jobs than cores"))
    p.add_argument("--executor", choices=("local", "dask"), default=None,
                   help=h("where tasks run: local worker processes (default) or dask"))
    p.add_argument("--scheduler", metavar="ADDRESS", help=h("Dask scheduler address"))
    p.add_argument("--task-memory", type=parse_size, default=None, metavar="SIZE",
                   help=h("memory (address space) limit of each worker, e.g. 8G; 0 = none "
                          "(default: 3/4 of the machine's memory over the jobs)"))
    p.add_argument("--task-time-limit", type=_positive_seconds, default=3600.0, metavar="S",
                   help=h("wall time one instance's task may take before its worker is "
                          "stopped and its rows fail (default 3600; 0 = none)"))
    p.add_argument("--restart", action="store_true",
                   help=h("discard what --out and its journal hold and start afresh"))
    p.add_argument("--no-progress", action="store_true", help=h("no progress bar on stderr"))


def add_parser(subparsers: argparse._SubParsersAction) -> None:
    """Register ``batch``."""
    from ..batch.config import MAX_STATES

    p = subparsers.add_parser(
        "batch",
        help="evaluate policies on many instance files (resumable, parallel, isolated)",
        description=(
            "Evaluate every policy on every instance: exact expected cost where the "
            "enumeration fits (else Monte-Carlo with a 95% CI), lower bound, optimum, gaps, "
            "times. Results are written as they finish; rerun the same command to resume. "
            "Exit codes: 0 ok (policies that do not fit an instance are skipped), 1 some "
            "inputs or policies failed, 2 usage error, 130 interrupted."
        ),
    )
    p.add_argument("paths", nargs="+", metavar="PATH", help="instance files, folders or globs")
    p.add_argument("--out", metavar="FILE", help="results file, .parquet or .csv")
    p.add_argument("--movement", choices=("direct", "walk"), default="direct")
    p.add_argument("--time-limit", type=_positive_seconds, default=60.0, metavar="S",
                   help="seconds for the bounds and the exact solver of one instance together "
                   "(default 60; 0 = none)")
    p.add_argument("--max-states", type=int, default=None,
                   help=f"belief-state limit of one exact evaluation (default {MAX_STATES}; "
                   "beyond it, auto simulates)")
    add_arguments(p)
    p.add_argument("--json", action="store_true", help="print the rows as a JSON array")
    p.set_defaults(run=run)


def _policies(args: argparse.Namespace) -> list:
    """--policy names with their --policy-param settings (objects where given)."""
    from ..batch.runner import policy_specs
    from ..policies.base import get

    specs = policy_specs(args.policy or ["all"])
    params: dict[str, dict[str, Any]] = {}
    for name, key, value in args.policy_param or []:
        params.setdefault(name, {})[key] = value
    names = [s if isinstance(s, str) else s.name for s in specs]
    unknown = sorted(set(params) - set(names))
    if unknown:
        raise ValueError(f"--policy-param names {unknown[0]!r}, which is not among the "
                         f"policies of this run ({', '.join(names)})")
    out = []
    for spec, name in zip(specs, names, strict=True):
        if name in params:
            try:
                out.append(get(name, **params[name]))
            except TypeError as exc:
                raise ValueError(f"--policy-param {name}: {exc}") from None
        else:
            out.append(spec)
    return out


def config_of(args: argparse.Namespace):
    """The :class:`~sh_opt.batch.config.BatchConfig` of parsed batch arguments."""
    from ..batch.config import BatchConfig

    given = {
        "method": args.method, "n_hunts": args.hunts, "seed": args.seed,
        "movement": args.movement, "max_states": args.max_states, "jobs": args.jobs,
        "executor": args.executor, "scheduler": args.scheduler,
        "task_memory": args.task_memory, "bound": "none" if args.no_bound else args.bound,
    }
    cfg = BatchConfig.from_overrides(
        None, **{k: v for k, v in given.items() if v is not None},
        time_limit=args.time_limit, task_time_limit=args.task_time_limit,
        force_jobs=args.force_jobs, out=args.out, restart=args.restart,
        progress=not args.no_progress,
    )
    if args.no_bound and args.bound not in (None, "none"):
        raise ValueError(f"--no-bound and --bound {args.bound} contradict each other")
    return cfg


def _table(frame) -> str:
    from ..batch.runner import common_instances

    cols = ["instance", "policy", "method", "expected_cost", "ci95_low", "ci95_high",
            "lower_bound", "gap_to_lower_bound", "ratio_to_offline", "status"]
    if frame.empty:
        return "(no rows)"
    if len(frame) <= 60:
        return frame[cols].to_string(index=False, float_format=lambda x: f"{x:.4g}")
    # one line per policy, over the instances every policy has a row for (comparable means)
    common = common_instances(frame)
    summary = common.groupby("policy", sort=False).agg(
        instances=("instance_hash", "nunique"),
        mean_cost=("expected_cost", "mean"),
        mean_ratio_to_offline=("ratio_to_offline", "mean"),
        mean_gap_to_lower_bound=("gap_to_lower_bound", "mean"),
    )
    failed = frame.groupby("policy", sort=False)["status"].agg(lambda s: int((s == "failed").sum()))
    summary["failed"] = failed.reindex(summary.index).fillna(0).astype(int)
    n_all = frame["instance_hash"].nunique()
    head = (f"means over the {common.attrs['n_instances']} of {n_all} instances on which every "
            f"policy has a row ({common.attrs['n_left_out']} left out: some policy failed or "
            "was skipped there)")
    return head + "\n" + summary.to_string(float_format=lambda x: f"{x:.4g}")


def _clean(x: Any) -> Any:
    """A JSON value: NaN, infinities and missing strings become null."""
    import math

    import pandas as pd

    if x is None or x is pd.NA:
        return None
    if hasattr(x, "item"):
        x = x.item()
    if isinstance(x, float) and not math.isfinite(x):
        return None
    return x


def _with_cli_hint(msg: str) -> str:
    """A skip message whose Python advice to raise ``max_nodes`` (:data:`MAX_NODES_HINT`)
    becomes the flag that does it here, for the policy the message names."""
    from ..policies.bayes import MAX_NODES_HINT

    if MAX_NODES_HINT not in msg:
        return msg
    named = re.search(r"policy '([^']+)'", msg)
    name = named.group(1) if named else "bayes-open-loop"
    return (msg.replace(MAX_NODES_HINT, "raise max_nodes")
            + f"; on the command line: --policy-param {name}.max_nodes=N")


def run(args: argparse.Namespace, prog: str = "sh-opt batch") -> int:
    """Run ``batch``; returns the exit code."""
    from ..batch.runner import BatchInterrupted, expand_inputs, run_batch
    from ._out import check_out

    cfg = config_of(args)
    check_out(args.out)  # a missing folder is refused, not created: see the module docstring
    sources, errors = expand_inputs(args.paths)
    if not sources:  # nothing to do: a typo, not a batch with failures; write no results file
        raise FileNotFoundError("; ".join(errors) or "no instance file given")
    try:
        result = run_batch(args.paths, _policies(args), cfg)
    except BatchInterrupted as exc:
        print(f"{prog}: {exc}", file=sys.stderr)
        return 130
    for msg in result.notes:
        print(f"{prog}: note: {msg}", file=sys.stderr)
    for msg in result.skipped:
        print(f"{prog}: skipped: {_with_cli_hint(msg)}", file=sys.stderr)
    for msg in result.failures:
        print(f"{prog}: failed: {msg}", file=sys.stderr)
    if result.n_resumed:
        print(f"{prog}: {result.n_resumed} rows were already in {args.out}; "
              f"computed {result.n_tasks} instance(s)", file=sys.stderr)
    if args.json:
        records = [{k: _clean(v) for k, v in r.items()} for r in result.frame.to_dict("records")]
        print(json.dumps(records, indent=2))
    else:
        print(_table(result.frame))
        if args.out:
            print(f"{result.n_stored} rows in {args.out}")
    return EXIT_FAILED if result.failures else 0
