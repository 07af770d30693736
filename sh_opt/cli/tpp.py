"""``sh-opt tpp``: traveling purchaser problems (TPPLIB files).

    sh-opt tpp solve X.tpp [X2.tpp ...] [--time-limit S] [--open] [--distance RULE] [--json]
        [--out FILE.json]
    sh-opt tpp info X.tpp [--json]

``solve`` runs the exact branch-and-cut (:func:`sh_opt.tpp.solve`) and prints one table row
per file (or, with ``--json``, one JSON object per file: instance, status, cost, lower_bound,
gap, routing_cost, purchase_cost, tour (0-based), tour_ids (TPPLIB ids), runtime_s, ...: the
names of ``formulations/vocabulary.md``, :meth:`TPPResult.to_dict`). ``--out FILE`` also
writes them as JSON, atomically (all of it or, on an error, nothing): the object itself for one
file, a list in the order given for several (as ``sh-opt solve --out`` does). ``info``
summarises a file. The TPP options of ``sh-opt convert`` (rule, beta, markets, products, seed)
are defined here too (:func:`convert_options`).
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Any

from ..instance import Instance
from ..tpp import DISTANCE_RULES, RULES, TPPInstance, read_tpp, solve, to_hunt
from ._out import check_out

__all__ = ["add_parser", "run", "convert_options", "convert_tpp"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("tpp", help="solve or inspect TPPLIB traveling purchaser files",
                              description=__doc__.split("\n\n", 1)[0])
    sub = p.add_subparsers(dest="tpp_command", required=True)
    s = sub.add_parser("solve", help="solve .tpp files exactly (branch-and-cut on HiGHS)")
    s.add_argument("files", nargs="+", metavar="X.tpp")
    s.add_argument("--time-limit", type=float, default=None, metavar="S",
                   help="seconds per file; then the best tour and a certified lower bound")
    s.add_argument("--open", action="store_true",
                   help="open path from the depot (scavenger hunt) instead of a closed tour")
    s.add_argument("--distance", choices=DISTANCE_RULES, default="floor",
                   help="distance rule (default floor: the published TPPLIB optima)")
    s.add_argument("--tree", choices=("auto", "ours", "highs"), default="auto",
                   help="search tree: ours (our cuts at every node), HiGHS's MILP, or auto "
                        "(default: ours up to 60 nodes and on a root gap below 1.5%% or "
                        "above 9%%; formulations/tpp.md)")
    s.add_argument("--json", action="store_true", help="one JSON object per file")
    s.add_argument("--out", default=None, metavar="FILE",
                   help="also write the results as one JSON list to FILE (atomic)")
    s.set_defaults(run=run)
    i = sub.add_parser("info", help="summarise .tpp files")
    i.add_argument("files", nargs="+", metavar="X.tpp")
    i.add_argument("--distance", choices=DISTANCE_RULES, default="floor")
    i.add_argument("--json", action="store_true")
    i.set_defaults(run=run)


def _info(tpp: TPPInstance) -> dict[str, Any]:
    import numpy as np

    d = tpp.dist
    n = tpp.n_nodes
    viol = sum(
        1 for a in range(n) for b in range(a + 1, n) if np.any(d[a] + d[:, b] < d[a, b] - 1e-9)
    )
    return {
        "instance": tpp.name,
        "nodes": n,
        "products": tpp.n_products,
        "offers": int((tpp.quantity > 0).sum()),
        "capacitated": tpp.capacitated,
        "total_demand": int(tpp.demand.sum()),
        "distance": tpp.distance,
        "triangle_violations": viol,
        "pairs": n * (n - 1) // 2,
    }


def run(args: argparse.Namespace) -> int:
    out = getattr(args, "out", None)
    check_out(out)  # before any (long) solve starts; None (info, no --out) passes
    results: list[dict[str, Any]] = []
    for path in args.files:
        tpp = read_tpp(path, distance=args.distance)
        if args.tpp_command == "info":
            row = {**_info(tpp), "path": Path(path).as_posix()}  # as every command's JSON
            if args.json:
                print(json.dumps(row), flush=True)
            else:
                print(" ".join(f"{k}={v}" for k, v in row.items()), flush=True)
            continue
        res = solve(tpp, open_path=args.open, time_limit=args.time_limit, tree=args.tree)
        row = {**res.to_dict(), "path": Path(path).as_posix()}  # as every command's JSON
        results.append(row)
        if args.json:
            print(json.dumps(row, allow_nan=False), flush=True)
        else:
            print(f"{res.instance:28s} cost={res.cost:g} lower_bound="
                  f"{res.lower_bound:g} gap={res.gap:.4%} status={res.status.value} "
                  f"routing={res.routing_cost:g} purchase={res.purchase_cost:g} "
                  f"visits={len(res.tour)} time={res.runtime_s:.2f}s", flush=True)
    if out is not None and args.tpp_command == "solve":
        from .._io import atomic_write

        payload = results[0] if len(results) == 1 else results  # as ``sh-opt solve --out``
        atomic_write(out, json.dumps(payload, indent=1, allow_nan=False) + "\n")
    return 0


# ---------------------------------------------------------------------- sh-opt convert hook
def convert_options(parser: argparse.ArgumentParser) -> None:
    """Add the ``.tpp`` conversion options to ``sh-opt convert``."""
    g = parser.add_argument_group("TPPLIB input (.tpp)")
    g.add_argument("--rule", choices=RULES, default="softmax",
                   help="market probabilities (default softmax)")
    g.add_argument("--beta", type=float, default=1.0, help="softmax inverse temperature")
    g.add_argument("--markets", type=int, default=3, metavar="S",
                   help="keep the S cheapest markets of each product (0 = all; default 3)")
    g.add_argument("--products", type=int, default=None, metavar="K",
                   help="keep a seeded sample of K products")
    g.add_argument("--seed", type=int, default=0, help="seed of the sample and Dirichlet draws")
    g.add_argument("--distance", choices=DISTANCE_RULES, default="floor",
                   help="distance rule of the costs (default floor)")


def convert_tpp(tpp: TPPInstance, args: argparse.Namespace) -> Instance:
    """``sh-opt convert`` hook: a read TPP file -> hunt with the command's options.

    Options missing from ``args`` take the defaults of :func:`sh_opt.tpp.to_hunt`, so other
    commands can call ``convert.to_instance(obj, args)`` for the default conversion.
    """
    distance = getattr(args, "distance", tpp.distance)
    if distance != tpp.distance:
        tpp = tpp.with_distance(distance)
    markets = getattr(args, "markets", 3)
    return to_hunt(tpp, getattr(args, "rule", "softmax"), beta=getattr(args, "beta", 1.0),
                   markets=markets or None, products=getattr(args, "products", None),
                   seed=getattr(args, "seed", 0) or 0)
