"""``sh-opt demo``: every registered policy on the paper's lab, as one comparison table.

    sh-opt demo [--instance PATH] [--hunts N] [--seed S] [--movement direct|walk] [--json]

The default instance is ``instances/paper/lab.json`` (the lab of the paper, from the paper
simulator's ``bwi.dat``), looked up from the current folder, then from the source checkout.
``make demo`` runs this command.

The table is assembled from *column builders* (:data:`COLUMN_BUILDERS`): each takes the
instance, the policy names and the parsed options and returns a DataFrame indexed by policy
name; the demo joins them side by side. Adding a column (say an exact evaluation) is one
function appended to that list.
"""

from __future__ import annotations

import argparse
import json
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any

import pandas as pd

from ..formats import read_instance
from ..instance import Instance
from ..simulate import simulate
from ..stats import summarize
from .evaluate import exact_columns
from .simulate import _clean, add_common_options, format_table, policy_names, report_skipped

__all__ = ["add_parser", "run", "COLUMN_BUILDERS", "monte_carlo_columns", "find_lab"]

LAB = Path("instances") / "paper" / "lab.json"

ColumnBuilder = Callable[[Instance, Sequence[str], argparse.Namespace], pd.DataFrame]


def monte_carlo_columns(
    instance: Instance, policies: Sequence[str], args: argparse.Namespace
) -> pd.DataFrame:
    """Mean simulated cost, its 95% interval and the mean number of moves, per policy (a policy
    that cannot run is skipped: reported on stderr, its row left empty, exit 1)."""
    df = simulate(instance, policies, n_hunts=args.hunts, seed=args.seed, movement=args.movement,
                  on_error="skip")
    report_skipped(df.attrs.get("skipped", {}))
    args.skipped = bool(df.attrs.get("skipped"))
    s = summarize(df).set_index("policy")
    return pd.DataFrame(
        {
            "mc mean": s["mean"],
            "mc 95% low": s["ci95_low"],
            "mc 95% high": s["ci95_high"],
            "mc visits": df.groupby("policy", sort=False)["visits"].mean(),
        }
    )


#: The builders whose columns make up the demo table, left to right.
COLUMN_BUILDERS: list[ColumnBuilder] = [monte_carlo_columns, exact_columns]


def find_lab(path: str | None = None) -> Path:
    """The demo instance: ``path`` if given, else ``instances/paper/lab.json`` (cwd, checkout).

    Raises
    ------
    FileNotFoundError
        If no such file exists; the message names the places looked at.
    """
    if path is not None:
        return Path(path)
    tried = list(dict.fromkeys([Path.cwd() / LAB, Path(__file__).resolve().parents[2] / LAB]))
    for p in tried:
        if p.is_file():
            return p
    raise FileNotFoundError(
        f"demo instance not found; looked for {', '.join(str(p) for p in tried)} "
        "(give one with --instance PATH)"
    )


def comparison(
    instance: Instance, policies: Sequence[str], args: argparse.Namespace,
    builders: Sequence[ColumnBuilder] | None = None,
) -> pd.DataFrame:
    """The demo table: one row per policy, the builders' columns side by side."""
    parts = [b(instance, policies, args) for b in (builders or COLUMN_BUILDERS)]
    table = pd.concat(parts, axis=1).reindex(list(policies))
    table.index.name = "policy"
    return table.reset_index()


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "demo",
        help="compare every policy on the paper's lab instance",
        description=__doc__.split("\n\n", 1)[0],
    )
    p.add_argument("--instance", metavar="PATH", default=None,
                   help=f"instance to use instead of {LAB}")
    add_common_options(p)
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    path = find_lab(args.instance)
    instance = read_instance(path)
    policies = policy_names(args.policy)
    table = comparison(instance, policies, args)
    if args.json:
        recs = [{k: _clean(v) for k, v in r.items()} for r in table.to_dict(orient="records")]
        # ``n_hunts`` is the vocabulary's name; ``hunts`` stays one release as its old spelling
        print(json.dumps({"instance": instance.name, "path": str(path), "n_hunts": args.hunts,
                          "hunts": args.hunts, "seed": args.seed, "movement": args.movement,
                          "rows": recs}, indent=2))
        return 1 if getattr(args, "skipped", False) else 0
    print(
        f"{instance.name or path.name}: {instance.n_nodes} nodes, {instance.n_objects} objects, "
        f"start {instance.nodes[instance.start]!r}; movement {args.movement!r}; "
        f"{args.hunts} hunts (seed {args.seed}), the same arrangements for every policy"
    )
    print()
    print(format_table(table))
    return 1 if getattr(args, "skipped", False) else 0
