"""The knowledge-base page's numbers: per-node probabilities of one object, finds, the map."""

from __future__ import annotations

import json
from typing import Any

from markupsafe import Markup
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ...instance import Instance
from ..models import Environment, Hunt, Proof
from .mapsvg import node_probabilities, render_map
from .render import PageError

__all__ = ["map_context", "proof_counts"]

_RANK = {"verified": 2, "unverified": 1, "rejected": 0}


def proof_counts(s: Session, env_id: int, obj: str) -> dict[str, dict[str, int]]:
    """``{node: {state: number of proofs}}`` of ``obj`` in the environment's hunts (read only)."""
    rows = s.execute(
        select(Proof.node, Proof.state, func.count(Proof.id))
        .join(Hunt, Hunt.id == Proof.hunt_id)
        .where(Hunt.environment_id == env_id, Proof.object == obj)
        .group_by(Proof.node, Proof.state)
    ).all()
    out: dict[str, dict[str, int]] = {}
    for node, state, n in rows:
        out.setdefault(node, {})[state] = int(n)
    return out


def map_context(s: Session, env: Environment, obj: str | None) -> dict[str, Any]:
    """Template context of the map: the chosen object, the SVG and one table row per node.

    The probabilities are those of :func:`sh_opt.service.services.knowledge_instance` (the
    prior every planner gets); the typed-in column is the environment's own prior (uniform
    over the nodes for an object that only a task names).
    """
    from .. import services

    typed = Instance.from_dict(json.loads(env.instance_json))
    kb = services.knowledge_instance(s, env.id)
    names = [o.name for o in kb.objects]
    if not names:
        return {"objects": [], "chosen": None, "svg": None, "rows": []}
    if obj is None or obj == "":
        obj = names[0]
    elif obj not in names:
        raise PageError(404, f"environment {env.name!r} has no object {obj!r}")
    probs = node_probabilities(kb, obj)
    if obj in typed.object_index:
        prior = node_probabilities(typed, obj)
    else:
        prior = {n: 1.0 / typed.n_nodes for n in typed.nodes}
    counts = proof_counts(s, env.id, obj)
    markers = {
        node: max(states, key=lambda st: _RANK.get(st, -1)) for node, states in counts.items()
    }
    rows = [
        {
            "node": n,
            "p": probs.get(n, 0.0),
            "prior": prior.get(n, 0.0),
            "verified": counts.get(n, {}).get("verified", 0),
            "unverified": counts.get(n, {}).get("unverified", 0),
            "rejected": counts.get(n, {}).get("rejected", 0),
            "start": i == typed.start,
        }
        for i, n in enumerate(typed.nodes)
    ]
    svg = render_map(
        typed, probs, proofs=markers, title=f"{env.name}: where is the {obj}?"
    )
    return {
        "objects": names,
        "chosen": obj,
        "svg": Markup(svg),  # built by render_map, every text in it escaped
        "rows": rows,
        "n_verified": sum(r["verified"] for r in rows),
    }
