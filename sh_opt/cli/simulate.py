"""``sh-opt simulate``: Monte-Carlo comparison of policies on one instance.

    sh-opt simulate PATH --policy NAME [--policy NAME ...] --hunts N --seed S
                    [--movement direct|walk] [--arrangements stored] [--json] [--out FILE]

Every policy meets the same sampled arrangements (common random numbers). The human output is
a table (mean cost with its 95% Student-t interval, per policy, then paired t-tests against
the policy with the lowest mean among those that do not see the arrangement); ``--json``
prints a JSON array with one object per policy; ``--out`` also writes the per-hunt rows (CSV,
or Parquet for a ``.parquet`` name), atomically. ``--arrangements stored`` runs the
instance's stored arrangements (e.g. the robot runs) instead, one hunt each; its JSON
``method`` is then ``"stored-arrangements"``, and ``--hunts`` with it is refused (exit 2).

A policy that cannot run on the instance (it refuses it, loops, or needs a missing optional
dependency) is skipped: its reason goes to stderr as ``sh-opt: policy 'NAME' skipped: ...``,
the others are reported, and the exit code is 1 (2 if no policy could run; a single policy's
failure is an error, exit 2). A number of hunts
whose arrays would not fit in memory is refused before any work (exit 2).
"""

from __future__ import annotations

import argparse
import io
import json
import math
import sys
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from .._io import atomic_write
from ..defaults import N_HUNTS
from ..errors import PolicyError
from ..formats import read_instance
from ..hunt import MOVEMENTS
from ..policies import get, resolve_specs
from ..policies.bayes import MAX_NODES_HINT
from ..simulate import simulate
from ..stats import paired_tests, summarize
from ._out import check_out

__all__ = ["add_parser", "run", "summary_records", "format_table", "policy_names",
           "report_skipped", "cli_reason"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "simulate",
        help="Monte-Carlo costs of policies on one instance",
        description=__doc__.split("\n\n", 1)[0],
    )
    p.add_argument("path", metavar="PATH", help="instance file")
    add_common_options(p)
    p.add_argument(
        "--arrangements", choices=["stored"], default=None,
        help="run the instance's stored arrangements (one hunt each) instead of sampling",
    )
    p.add_argument(
        "--out", metavar="FILE", default=None,
        help="also write the per-hunt rows: CSV, or Parquet if FILE ends in .parquet",
    )
    # None = not given (the default N_HUNTS applies): a given --hunts is refused with
    # --arrangements stored rather than ignored
    p.set_defaults(run=run, hunts=None)


def add_common_options(p: argparse.ArgumentParser, hunts: int = N_HUNTS) -> None:
    """The options ``simulate`` shares with ``demo``: --policy, --hunts, --seed, ..."""
    p.add_argument(
        "--policy", action="append", metavar="NAME", default=None,
        help="policy to run (repeatable; 'all' = every registered policy; default: all)",
    )
    p.add_argument("--hunts", type=_positive, default=hunts, metavar="N",
                   help=f"number of sampled hunts (default {hunts})")
    p.add_argument("--seed", type=int, default=0, metavar="S",
                   help="seed of the arrangement sampler (default 0)")
    p.add_argument("--movement", choices=MOVEMENTS, default="direct",
                   help="movement model (default direct)")
    p.add_argument("--json", action="store_true", help="print JSON instead of a table")


def _positive(text: str) -> int:
    try:
        value = int(text)
    except ValueError:
        value = 0
    if value < 1:
        raise argparse.ArgumentTypeError(f"expected a positive integer, got {text!r}")
    return value


def policy_names(requested: Sequence[str] | None) -> list[str]:
    """The ``--policy`` values, with ``all`` (or nothing) meaning every registered policy
    (:func:`sh_opt.policies.resolve_specs`; unknown names fail here, before any work)."""
    return [str(n) for n in resolve_specs(list(requested or ["all"]))]


def report_skipped(skipped: dict[str, str]) -> None:
    """One stderr line per skipped policy: ``sh-opt: policy 'NAME' skipped: reason``."""
    for name, reason in skipped.items():
        print(f"sh-opt: policy {name!r} skipped: {reason}", file=sys.stderr)


def cli_reason(name: str, reason: str, command: str) -> str:
    """Why policy ``name`` cannot run, said for ``sh-opt COMMAND`` (simulate, evaluate): the
    policy's Python advice to raise ``max_nodes``, a setting these commands have no option
    for, becomes what can be done (``sh-opt batch --policy-param``, or the Python keyword)."""
    if not reason.endswith(MAX_NODES_HINT):
        return reason
    return (reason.removesuffix(MAX_NODES_HINT)
            + f"sh-opt {command} has no option for max_nodes: run sh-opt batch PATH --policy "
              f"{name} --policy-param {name}.max_nodes=N, or from Python pass "
              f"sh_opt.policies.get({name!r}, max_nodes=N)")


def _clean(x: Any) -> Any:
    if isinstance(x, float) and not math.isfinite(x):
        return None
    if hasattr(x, "item"):
        return _clean(x.item())
    return x


def summary_records(df: pd.DataFrame, seed: int | None) -> list[dict[str, Any]]:
    """One JSON-ready dict per policy (NaN becomes ``null``).

    ``method`` is ``"monte-carlo"`` for sampled arrangements and ``"stored-arrangements"``
    when the hunts ran on given arrangements (then ``seed`` is ``null``).
    """
    method = "stored-arrangements" if df.attrs.get("arrangements") == "given" else "monte-carlo"
    out = []
    for row in summarize(df).itertuples(index=False):
        rec = {
            "instance": row.instance,
            "policy": row.policy,
            "method": method,
            "n_hunts": int(row.n_hunts),
            "expected_cost": row.mean,
            "ci95_low": row.ci95_low,
            "ci95_high": row.ci95_high,
            "std": row.std,
            "sem": row.sem,
            "movement": row.movement,
            "seed": seed,
        }
        out.append({k: _clean(v) for k, v in rec.items()})
    return out


def format_table(table: pd.DataFrame, floatfmt: str = "{:.2f}") -> str:
    """A plain, aligned text table (numbers right-aligned, NaN shown as ``-``)."""
    cols = list(table.columns)
    cells = [[str(c) for c in cols]]
    for row in table.itertuples(index=False):
        line = []
        for v in row:
            if isinstance(v, float):
                line.append("-" if math.isnan(v) else floatfmt.format(v))
            else:
                line.append(str(v))
        cells.append(line)
    width = [max(len(r[i]) for r in cells) for i in range(len(cols))]
    numeric = [pd.api.types.is_numeric_dtype(table[c]) for c in cols]
    lines = []
    for r, row in enumerate(cells):
        parts = [
            (v.rjust(w) if numeric[i] else v.ljust(w)) for i, (v, w) in enumerate(zip(row, width,
                                                                                      strict=True))
        ]
        lines.append("  ".join(parts).rstrip())
        if r == 0:
            lines.append("  ".join("-" * w for w in width))
    return "\n".join(lines)


def human_report(df: pd.DataFrame) -> str:
    """The summary table, then paired t-tests of each policy against the best mean."""
    s = summarize(df)
    visits = df.groupby("policy", sort=False)["visits"].mean()
    dtime = df.groupby("policy", sort=False)["decision_time_s"].mean() * 1e3
    table = pd.DataFrame(
        {
            "policy": s["policy"],
            "hunts": s["n_hunts"],
            "mean cost": s["mean"],
            "95% CI low": s["ci95_low"],
            "95% CI high": s["ci95_high"],
            "std": s["std"],
            "visits": s["policy"].map(visits).to_numpy(),
            "decide ms/hunt": s["policy"].map(dtime).to_numpy(),
        }
    )
    inst, mov = s["instance"].iloc[0], s["movement"].iloc[0]
    how = ("the given arrangements, one hunt each" if df.attrs.get("arrangements") == "given"
           else "Monte-Carlo, common random numbers")
    text = [f"instance {inst!r}, movement {mov!r}, {how}", "", format_table(table)]
    # compare against the best policy that does not see the arrangement (bounds are no rivals)
    fair = s[[not get(p).clairvoyant for p in s["policy"]]]
    if len(s) > 1 and len(fair):
        best = fair.loc[fair["mean"].idxmin(), "policy"]
        pt = paired_tests(df)
        pt = pt[(pt.policy_a == best) | (pt.policy_b == best)].copy()
        flip = pt.policy_a != best  # express every difference as other - best
        other = pt.policy_a.where(flip, pt.policy_b)
        sign = flip.map({True: 1.0, False: -1.0})
        low = pt.ci95_low.where(flip, -pt.ci95_high)
        high = pt.ci95_high.where(flip, -pt.ci95_low)
        comp = pd.DataFrame(
            {
                "policy": other.to_numpy(),
                f"minus {best}": (pt.mean_diff * sign + 0.0).to_numpy(),  # no -0
                "95% CI low": (low + 0.0).to_numpy(),
                "95% CI high": (high + 0.0).to_numpy(),
                "p (paired t)": [_p_text(p) for p in pt.p_value],
            }
        )
        text += ["", f"paired differences against the best mean ({best}):",
                 format_table(comp, "{:.4g}")]
    return "\n".join(text)


def _p_text(p: float) -> str:
    if math.isnan(p):
        return "-"
    return "< 1e-300" if p < 1e-300 else f"{p:.3g}"


def write_rows(df: pd.DataFrame, path: str) -> None:
    """Write the per-hunt rows atomically: Parquet for ``*.parquet``, else CSV."""
    plain = pd.DataFrame(df)
    plain.attrs = {}
    if path.endswith(".parquet"):
        buf = io.BytesIO()
        plain.to_parquet(buf, index=False)
        atomic_write(path, buf.getvalue())
    else:
        atomic_write(path, plain.to_csv(index=False))


def run(args: argparse.Namespace) -> int:
    if args.arrangements and args.hunts is not None:
        raise ValueError(f"--hunts {args.hunts} and --arrangements {args.arrangements} do not go "
                         "together: stored arrangements run one hunt each")
    names = policy_names(args.policy)
    check_out(args.out)
    instance = read_instance(args.path)
    try:
        df = simulate(
            instance,
            names,
            n_hunts=None if args.arrangements else (N_HUNTS if args.hunts is None else args.hunts),
            seed=args.seed,
            movement=args.movement,
            arrangements=args.arrangements,
            on_error="skip" if len(names) > 1 else "raise",  # one policy: its error is the error
        )
    except PolicyError as exc:
        reason = cli_reason(names[0], str(exc), "simulate")
        if reason == str(exc):
            raise
        raise PolicyError(reason) from None
    skipped = df.attrs.get("skipped", {})
    report_skipped({n: cli_reason(n, r, "simulate") for n, r in skipped.items()})
    if df.empty:
        return 2
    if args.out:
        write_rows(df, args.out)
    if args.json:
        seed = None if args.arrangements else args.seed
        path = Path(args.path).as_posix()  # the input file, as every command's JSON names it
        print(json.dumps([{**r, "path": path} for r in summary_records(df, seed)], indent=2))
    else:
        print(human_report(df))
    return 1 if skipped else 0
