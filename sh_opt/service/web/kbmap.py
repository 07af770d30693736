"""The knowledge-base page's numbers: per-node probabilities of one object, finds, the map."""

from __future__ import annotations

import json
from typing import Any

from markupsafe import Markup
from sqlalchemy import func, select
from sqlalchemy.orm import Session

from ...instance import Instance
from ..models import Environment, Hunt, Proof
from .mapsvg import render_map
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

    The numbers are the backend's knowledge base (:func:`sh_opt.service.services.knowledge`):
    ``p now`` is the prior every planner gets (the Dirichlet posterior mean, per node: a
    placement's nodes share its probability), ``typed-in`` the environment's own prior
    (``pseudo-count / strength``; uniform for an object that only a task names), and the proof
    columns count pictures by state (several verified pictures of one object at one node in one
    hunt are one find for the knowledge base).
    """
    from .. import services

    kb = services.knowledge(s, env.id)
    by_name = {o["name"]: o for o in kb["objects"]}
    if not by_name:
        return {"objects": [], "chosen": None, "svg": None, "rows": []}
    if obj is None or obj == "":
        obj = next(iter(by_name))
    elif obj not in by_name:
        raise PageError(404, f"environment {env.name!r} has no object {obj!r}")
    k = by_name[obj]
    strength = float(kb["strength"])
    prior: dict[str, float] = {}
    for cat, alpha in zip(k["categories"], k["pseudo"], strict=True):
        for v in cat:
            prior[v] = prior.get(v, 0.0) + alpha / strength
    probs = {v: float(p) for v, p in k["nodes"].items()}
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
            "start": n == kb["start"],
        }
        for n in kb["nodes"]
    ]
    typed = Instance.from_dict(json.loads(env.instance_json))
    svg = render_map(typed, probs, proofs=markers, title=f"{env.name}: where is the {obj}?")
    return {
        "objects": list(by_name),
        "chosen": obj,
        "svg": Markup(svg),  # built by render_map, every text in it escaped
        "rows": rows,
        "n_finds": round(sum(k["counts"])),
    }
