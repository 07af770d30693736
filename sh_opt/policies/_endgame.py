"""The residual hunt of a belief, and ``mcts``'s exact-ish end-game on it.

:func:`residual_instance` builds, from a belief ``b`` of an instance ``I``, the *residual
hunt*: an instance whose nodes are the robot's node and ``b``'s candidates (in that order,
names kept), whose costs are ``I``'s metric closure among them (a closure restricted to a
subset of nodes is its own closure, so no shortest path is lost), whose start is the robot's
node, and whose objects are ``b``'s unfound objects with their live placements and posterior
probabilities. Objects whose posterior is certain (one live placement) at the same placement
are merged into one object (named by joining the names with ``+``): each is found exactly when
that placement's nodes are first visited, so the merged hunt has the same costs for every
policy and fewer objects (fewer states for an exact or table-based solver).

Claim (checked in ``tests/policies/test_mcts_endgame.py`` by brute force on small
instances): the optimal expected cost of the residual hunt from its start equals the optimal
expected cost-to-go of ``I`` from ``b``. Why: the objects are independent a priori and stay
independent in the posterior; a node outside ``b``'s candidates can show nothing any more, so
visiting it only costs (and the closure already lets a move pass through it); the visited
placements are eliminated, so the posterior restricted to the live placements is the residual
prior; and the start of the residual hunt shows nothing (every placement through the robot's
node is dead or found).

:class:`EndGame` decides at a belief whose residual hunt is small (at most ``max_support``
candidates and at most ``max_objects`` objects after merging) with a policy prepared on the
residual hunt (``table-rollout`` by default, its public class; rollout4 owns it) and memoises
the decision on the belief key, so the decision stays a function of the key.
"""

from __future__ import annotations

import time
from collections import defaultdict
from typing import Any

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from .base import Policy, get

__all__ = ["residual_instance", "residual_belief", "EndGame", "ENDGAME_SUPPORT",
           "ENDGAME_OBJECTS"]

#: Default size limits of :class:`EndGame`: residual candidates and (merged) objects.
ENDGAME_SUPPORT = 20
ENDGAME_OBJECTS = 24


def residual_instance(belief: Belief, merge: bool = True) -> tuple[Instance, np.ndarray]:
    """The residual hunt of ``belief`` and the global index of each of its nodes.

    Parameters
    ----------
    belief
        A belief of a hunt that is not over.
    merge
        Merge the objects that are certain at the same placement (see the module docstring).

    Returns
    -------
    (Instance, numpy.ndarray)
        The residual instance (node 0 is the robot's node, its start) and ``nodes`` with
        ``nodes[i]`` the index in ``belief.instance`` of the residual's node ``i``.

    Raises
    ------
    PolicyError
        If the hunt is over, or an unfound object has no live placement (the belief is
        inconsistent).
    """
    if belief.done:
        raise PolicyError("the hunt is over: it has no residual hunt")
    inst = belief.instance
    t = inst.tables
    post = belief.placement_posterior
    cand = [int(c) for c in belief.candidates if int(c) != belief.node]
    nodes = np.array([belief.node, *cand], dtype=np.int64)
    names = [inst.nodes[int(g)] for g in nodes]
    objects: dict[str, dict[tuple[str, ...], float]] = {}
    certain: dict[tuple[str, ...], list[str]] = defaultdict(list)
    for k in belief.unfound:
        obj = inst.objects[k]
        lo = int(t.first[k])
        live = {}
        for j, pl in enumerate(obj.placements):
            p = float(post[lo + j])
            if p > 0:
                live[tuple(inst.nodes[n] for n in pl.nodes)] = p
        if not live:
            raise PolicyError(f"object {obj.name!r} is unfound but has no live placement: "
                              "the belief is inconsistent")
        if merge and len(live) == 1:
            certain[next(iter(live))].append(obj.name)
            continue
        total = sum(live.values())
        objects[obj.name] = {loc: p / total for loc, p in live.items()}
    for loc, group in certain.items():
        objects["+".join(group)] = {loc: 1.0}
    cost = inst.cost[np.ix_(nodes, nodes)]
    res = Instance.from_matrix(cost, objects, nodes=names, start=names[0],
                               name=f"{inst.name}|residual")
    return res, nodes


def residual_belief(residual: Instance) -> Belief:
    """The residual hunt's belief at its start, the start observed (it shows nothing)."""
    return Belief.prior(residual).observe_mask(residual.start, 0)


class EndGame:
    """Decisions on small residual hunts by a policy prepared on each residual hunt.

    Parameters
    ----------
    policy
        Registry name of a deterministic policy (default ``"table-rollout"``).
    params
        Its settings (``None``: ``{"table_entries": 2**20}`` for ``table-rollout``, small
        tables that build in milliseconds).
    max_support, max_objects
        The end-game takes a belief when its residual hunt has at most this many candidates
        and (merged) objects.
    """

    def __init__(self, policy: str = "table-rollout", params: dict | None = None,
                 max_support: int = ENDGAME_SUPPORT, max_objects: int = ENDGAME_OBJECTS) -> None:
        if not (isinstance(max_support, int) and max_support >= 1):
            raise ValueError(f"endgame max_support={max_support!r} not understood; "
                             "expected >= 1")
        if not (isinstance(max_objects, int) and max_objects >= 1):
            raise ValueError(f"endgame max_objects={max_objects!r} not understood; "
                             "expected >= 1")
        self.policy = policy
        if params is None:
            params = {"table_entries": 1 << 20} if policy == "table-rollout" else {}
        self.params = dict(params)
        self.max_support = max_support
        self.max_objects = max_objects
        self.decisions: dict[tuple[int, int, int], int] = {}
        self.counts = {"decisions": 0, "too_many_objects": 0}
        self.time_s = 0.0

    def fits(self, belief: Belief) -> bool:
        """Whether ``belief``'s candidates are few enough to try (objects checked later)."""
        return 0 < len(belief.candidates) <= self.max_support

    def choose(self, belief: Belief) -> int | None:
        """The end-game's move at ``belief`` (a global node), or ``None`` if it does not fit."""
        if not self.fits(belief):
            return None
        hit = self.decisions.get(belief.key)
        if hit is not None:
            return hit
        t0 = time.perf_counter()
        res, nodes = residual_instance(belief)
        if res.n_objects > self.max_objects:
            self.counts["too_many_objects"] += 1
            return None
        pol: Policy = get(self.policy, **self.params)
        pol.prepare(res)
        a = int(nodes[int(pol.choose(residual_belief(res)))])
        if a == belief.node:
            raise PolicyError(f"end-game policy {self.policy!r} stayed at node "
                              f"{belief.instance.nodes[belief.node]!r}")
        self.decisions[belief.key] = a
        self.counts["decisions"] += 1
        self.time_s += time.perf_counter() - t0
        return a

    def info(self) -> dict[str, Any]:
        """Counts and time spent (residual built, policy prepared and run)."""
        return {"policy": self.policy, "max_support": self.max_support,
                "max_objects": self.max_objects, **self.counts, "time_s": self.time_s}
