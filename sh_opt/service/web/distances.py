"""Distance a robot travelled in a hunt, against the offline optimum — and which one.

Decisions (the robots page labels every number with where it comes from):

* **Travelled.** The distance the robot reported when it finished the hunt
  (``Hunt.travelled``) if it did; else the length of the path it reported (``Hunt.path``, on
  the metric closure ``Instance.cost``, from the start); else the length of the walk from the
  start through the nodes of its proofs in upload order — a *lower bound*, since a robot also
  drives to nodes where it finds nothing.
* **Realised offline optimum** — the yardstick of the hunt as it turned out: the shortest open
  path from the start that visits a node where each object of the hunt was found (verified
  finds only), i.e. what a robot that had known the arrangement would have driven. It is the
  backend's ``hunt_summary(...)["offline_optimum"]`` (computed with :mod:`sh_opt.routing`); it
  is unknown until every object of the hunt has a verified proof. travelled / realised is the
  hunt's competitive ratio (≥ 1 when ``travelled`` is the true distance).
* **Expected offline optimum** of the instance the hunt planned on (the knowledge base's prior
  when the hunt was made): ``sh_opt.evaluate(instance, "offline-optimal").expected_cost``, the
  perfect-information lower bound on every policy's expected cost. It does not depend on what
  happened, so it is shown beside, not divided into. Computed exactly when the instance has at
  most :data:`MAX_ARRANGEMENTS` arrangements, else not shown (cached per instance text).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Sequence
from dataclasses import dataclass
from functools import lru_cache
from typing import Any

from ...instance import Instance

__all__ = ["HuntDistances", "hunt_distances", "expected_offline", "walk_length", "MAX_ARRANGEMENTS"]

MAX_ARRANGEMENTS = 20_000
"""Largest arrangement count for which the page computes the expected offline optimum."""


@dataclass(frozen=True)
class HuntDistances:
    """The distances shown for one hunt (``None`` where not known)."""

    travelled: float | None
    travelled_source: str
    realised_offline: float | None
    expected_offline: float | None

    @property
    def ratio(self) -> float | None:
        """travelled / realised offline optimum (``None`` if either is unknown or it is 0)."""
        if self.travelled is None or not self.realised_offline:
            return None
        return self.travelled / self.realised_offline


def walk_length(instance: Instance, nodes: Sequence[str]) -> float:
    """Length of the walk from the start through ``nodes`` in order, on the metric closure.

    Raises
    ------
    KeyError
        If a node is not in the instance (the message names it).
    """
    idx = instance.node_index
    cur = instance.start
    total = 0.0
    for name in nodes:
        if name not in idx:
            raise KeyError(f"node {name!r} is not in instance {instance.name!r}")
        nxt = idx[name]
        total += float(instance.cost[cur, nxt])
        cur = nxt
    return total


@lru_cache(maxsize=256)
def _expected_offline(digest: str, text: str) -> float | None:
    from ...exact.evaluate import evaluate

    inst = Instance.from_dict(json.loads(text))
    if inst.n_arrangements > MAX_ARRANGEMENTS:
        return None
    return float(evaluate(inst, "offline-optimal", distribution=False).expected_cost)


def expected_offline(instance_json: str) -> float | None:
    """Expected offline optimum of the instance in ``instance_json`` (``None`` if too large)."""
    return _expected_offline(hashlib.sha256(instance_json.encode()).hexdigest(), instance_json)


def hunt_distances(hunt: Any, proofs: Sequence[Any], summary: dict[str, Any]) -> HuntDistances:
    """The :class:`HuntDistances` of ``hunt`` (its proofs in upload order, its summary)."""
    inst = Instance.from_dict(json.loads(hunt.instance_json))
    if hunt.travelled is not None:
        travelled: float | None = float(hunt.travelled)
        source = "reported by the robot"
    elif hunt.path:
        path = list(hunt.path)
        if path and path[0] == inst.nodes[inst.start]:
            path = path[1:]
        travelled, source = walk_length(inst, path), "length of the reported path"
    elif proofs:
        nodes = [p.node for p in sorted(proofs, key=lambda p: p.id)]
        travelled = walk_length(inst, nodes)
        source = "at least: start → the proofs' nodes in upload order"
    else:
        travelled, source = None, "not reported yet"
    realised = summary.get("offline_optimum")
    return HuntDistances(
        travelled=travelled,
        travelled_source=source,
        realised_offline=None if realised is None else float(realised),
        expected_offline=expected_offline(hunt.instance_json),
    )
