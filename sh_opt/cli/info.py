"""``sh-opt info PATH``: what an instance holds.

Nodes, start, cost kind, whether the map is metric (every shortest path a direct edge, so the
``walk`` and ``direct`` movement models agree), each object's prior, the support size and the
number of arrangements (distinct ones, and stored ones). ``--json`` prints the same as JSON,
with ``path``, the file as given.
The file is read as ``sh_opt.read`` reads it: a TPPLIB ``.tpp`` is described as its default
conversion into a hunt, the instance ``sh-opt validate`` checks.
"""

from __future__ import annotations

import json
from pathlib import Path
from typing import Any

from ..formats import read
from ..instance import Instance

__all__ = ["add_parser", "run", "summary", "format_summary"]


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("info", help="describe an instance",
                              description=__doc__.split("\n\n", 1)[0].replace("``", ""))
    p.add_argument("path", metavar="PATH", help="instance file")
    p.add_argument("--format", dest="fmt", default=None, metavar="FMT",
                   help="input format (default: from the extension)")
    p.add_argument("--json", action="store_true", help="print JSON")
    p.set_defaults(run=run)


def summary(inst: Instance) -> dict[str, Any]:
    """The facts ``info`` prints, as a plain dict."""
    return {
        "name": inst.name,
        "nodes": list(inst.nodes),
        "start": inst.nodes[inst.start],
        "cost_kind": inst.cost_kind,
        "metric_map": inst.is_metric_map,
        "objects": [
            {"name": o.name,
             "prior": [{"nodes": [inst.nodes[n] for n in p.nodes], "p": p.prob}
                       for p in o.placements]}
            for o in inst.objects
        ],
        "support": sorted(inst.nodes[n] for n in inst.support),
        "n_arrangements": inst.n_arrangements,
        "stored_arrangements": [a.name for a in inst.arrangements],
        "metadata": dict(inst.metadata),
    }


def _names(names: list[str], shown: int = 20) -> str:
    if len(names) <= shown:
        return " ".join(names)
    return " ".join(names[:shown]) + f" ... ({len(names) - shown} more)"


def format_summary(s: dict[str, Any]) -> str:
    """Human-readable text of :func:`summary` (long node lists are cut after 20 names)."""
    metric = "yes (walk = direct)" if s["metric_map"] else "no (walk may pass through nodes)"
    lines = [
        f"instance     {s['name']!r}",
        f"nodes        {len(s['nodes'])}: {_names(s['nodes'])}",
        f"start        {s['start']}",
        f"costs        {s['cost_kind']}",
        f"metric map   {metric}",
        f"objects      {len(s['objects'])}",
    ]
    for o in s["objects"]:
        prior = ", ".join(f"{'+'.join(p['nodes'])} {p['p']:.4g}" for p in o["prior"])
        lines.append(f"  {o['name']:<12} {prior}")
    lines.append(f"support      {len(s['support'])} nodes: {_names(s['support'])}")
    stored = s["stored_arrangements"]
    lines.append(f"arrangements {s['n_arrangements']} possible, {len(stored)} stored"
                 + (f" ({', '.join(stored)})" if stored else ""))
    return "\n".join(lines)


def run(args: Any) -> int:
    s = summary(read(args.path, args.fmt))
    s = {"name": s["name"], "path": Path(args.path).as_posix(), **s}  # path: as every command
    print(json.dumps(s, indent=1) if args.json else format_summary(s))
    return 0
