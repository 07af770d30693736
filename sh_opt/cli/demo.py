"""``sh-opt demo``: every registered policy on the paper's lab, as one comparison table.

    sh-opt demo [--instance PATH] [--hunts N] [--seed S] [--movement direct|walk] [--json]

The default instance is ``instances/paper/lab.json`` (the lab of the paper, from the paper
simulator's ``bwi.dat``), looked up from the current folder, then from the source checkout.
``make demo`` runs this command.

The table is assembled from *column builders* (:data:`COLUMN_BUILDERS`): each takes the
instance, the policy names and the parsed options and returns a DataFrame indexed by policy
name, its columns named in the vocabulary (``formulations/vocabulary.md``); the demo joins them
side by side. Adding a column (say an exact evaluation) is one function appended to that list.

``--json`` prints ``{"instance", "path", "n_hunts", "seed", "movement", "rows"}``; each row has
``policy`` and the builders' columns under those vocabulary names (:data:`LABELS` maps each to
the printed table's label):

=======================  ===============  ==============================================
JSON key                 printed label    meaning
=======================  ===============  ==============================================
``mc_expected_cost``     ``mc mean``      mean simulated cost (method ``monte-carlo``)
``mc_ci95_low``          ``mc 95% low``   its 95% confidence interval, low end
``mc_ci95_high``         ``mc 95% high``  its 95% confidence interval, high end
``mc_visits``            ``mc visits``    mean number of visits per simulated hunt
``exact_expected_cost``  ``exact mean``   exact expected cost (method ``exact``)
``exact_std``            ``exact std``    exact standard deviation of the cost
=======================  ===============  ==============================================

Deprecated, kept for one release: each row also carries the printed labels as keys
(``"mc mean"``, ...: :data:`OLD_ROW_KEYS`), and the top level ``hunts`` beside ``n_hunts``.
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

__all__ = [
    "add_parser", "run", "COLUMN_BUILDERS", "LABELS", "OLD_ROW_KEYS", "monte_carlo_columns",
    "find_lab", "json_rows",
]

LAB = Path("instances") / "paper" / "lab.json"

ColumnBuilder = Callable[[Instance, Sequence[str], argparse.Namespace], pd.DataFrame]

#: The printed table's label of each column (a column not listed is printed under its name).
LABELS: dict[str, str] = {
    "mc_expected_cost": "mc mean",
    "mc_ci95_low": "mc 95% low",
    "mc_ci95_high": "mc 95% high",
    "mc_visits": "mc visits",
    "exact_expected_cost": "exact mean",
    "exact_std": "exact std",
}

#: Row keys of ``demo --json`` before the vocabulary names, written beside them for one
#: release (deprecated): the printed labels.
OLD_ROW_KEYS: dict[str, str] = dict(LABELS)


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
            "mc_expected_cost": s["mean"],
            "mc_ci95_low": s["ci95_low"],
            "mc_ci95_high": s["ci95_high"],
            "mc_visits": df.groupby("policy", sort=False)["visits"].mean(),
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


def json_rows(table: pd.DataFrame) -> list[dict[str, Any]]:
    """The rows of ``demo --json``: vocabulary keys, then the deprecated old keys (one release).

    >>> t = pd.DataFrame({"policy": ["p"], "mc_expected_cost": [2.5], "new_column": [1.0]})
    >>> json_rows(t)
    [{'policy': 'p', 'mc_expected_cost': 2.5, 'new_column': 1.0, 'mc mean': 2.5}]
    """
    rows = []
    for r in table.to_dict(orient="records"):
        row = {k: _clean(v) for k, v in r.items()}
        row.update({OLD_ROW_KEYS[k]: row[k] for k in r if k in OLD_ROW_KEYS})
        rows.append(row)
    return rows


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
        # ``n_hunts`` is the vocabulary's name; ``hunts`` stays one release as its old spelling
        print(json.dumps({"instance": instance.name, "path": path.as_posix(), "n_hunts": args.hunts,
                          "hunts": args.hunts, "seed": args.seed, "movement": args.movement,
                          "rows": json_rows(table)}, indent=2))
        return 1 if getattr(args, "skipped", False) else 0
    print(
        f"{instance.name or path.name}: {instance.n_nodes} nodes, {instance.n_objects} objects, "
        f"start {instance.nodes[instance.start]!r}; movement {args.movement!r}; "
        f"{args.hunts} hunts (seed {args.seed}), the same arrangements for every policy"
    )
    print()
    print(format_table(table.rename(columns=LABELS)))
    return 1 if getattr(args, "skipped", False) else 0
