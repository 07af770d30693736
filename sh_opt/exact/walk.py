"""The Bayes-optimal policy under the ``walk`` movement model (exact, for small maps).

Under ``walk`` the robot heading for a node follows the map's shortest path edge by edge and
observes every node it passes, so from node ``x`` it can move, in one step, to any
``h = next_hop[x, t]`` (cost ``e(x, h)``). Passing a node whose posterior is zero reveals
nothing, so, with ``A`` the set of such nodes (every visited node among them),

.. math::

    V(x, \\beta) = \\min_{m:\\, p_{any}(m) > 0}
        \\Big[ D_A(x, m)
        + \\sum_{\\text{outcomes } y \\text{ at } m} P(y)\\, V(m, \\beta_{m,y}) \\Big],
    \\qquad V = 0 \\text{ once every object is found},

where :math:`D_A(x, m)` is the shortest walk from ``x`` to ``m`` over next-hop moves whose
intermediate nodes all lie in ``A`` (a walk through another node with positive posterior
observes it first: that is the choice of that node). On a metric map :math:`D_A` is the
closure cost and this is the ``direct`` recursion of :func:`sh_opt.solve`.

The recursion is memoised on the belief key; it is plain Python, meant for maps of the
paper's size (``max_states`` bounds it). It is an independent check of :func:`sh_opt.solve`
under ``walk``: a ``direct`` robot can observe every node it passes by choosing it as its next
target at no extra cost, and free observations never hurt, so the two optima are equal, and
the re-planning ``optimal`` policy attains it under ``walk`` (``tests/exact/test_walk_optimum.py``
checks both on the shipped maps and on random incomplete maps).
"""

from __future__ import annotations

import heapq
import math
from dataclasses import dataclass

import numpy as np

from ..belief import Belief, outcome_distribution
from ..errors import PolicyError
from ..instance import Instance

__all__ = ["WalkSolution", "solve_walk"]


@dataclass(frozen=True)
class WalkSolution:
    """Value of the walk-optimal policy and the number of belief states it took."""

    expected_cost: float
    n_states: int


class _WalkDP:
    """Memoised walk recursion over belief states of one instance."""

    def __init__(self, instance: Instance, max_states: int) -> None:
        self.instance = instance
        self.max_states = max_states
        n = instance.n_nodes
        hop = instance.next_hop
        cost = instance.cost
        # one-step moves of the walk model: x -> next_hop[x, t], for every reachable t
        self.moves = [
            sorted({int(hop[x, t]) for t in range(n) if t != x and hop[x, t] >= 0})
            for x in range(n)
        ]
        self.cost = cost
        self.memo: dict[tuple[int, int, int], float] = {}

    def distances(self, belief: Belief) -> np.ndarray:
        """``D_A`` from the current node to every node (Dijkstra over next-hop moves)."""
        n = self.instance.n_nodes
        passable = belief.p_any <= 0
        dist = np.full(n, math.inf)
        x0 = belief.node
        dist[x0] = 0.0
        heap = [(0.0, x0)]
        done = np.zeros(n, dtype=bool)
        while heap:
            d, x = heapq.heappop(heap)
            if done[x]:
                continue
            done[x] = True
            if x != x0 and not passable[x]:
                continue  # a node with positive posterior ends the walk (it is observed)
            for h in self.moves[x]:
                nd = d + float(self.cost[x, h])
                if nd < dist[h] - 1e-12 * max(1.0, nd):
                    dist[h] = nd
                    heapq.heappush(heap, (nd, h))
        return dist

    def value(self, belief: Belief) -> float:
        """Optimal expected remaining cost from ``belief`` under ``walk``."""
        if belief.done:
            return 0.0
        key = belief.key
        if key in self.memo:
            return self.memo[key]
        if len(self.memo) >= self.max_states:
            raise PolicyError(
                f"walk-optimal recursion needs more than max_states={self.max_states} belief "
                f"states on {self.instance.name!r}"
            )
        best = min(self.options(belief).values())
        self.memo[key] = best
        return best

    def options(self, belief: Belief) -> dict[int, float]:
        """For each candidate node ``m``: ``D_A(x, m)`` + expected value after observing it."""
        dist = self.distances(belief)
        out: dict[int, float] = {}
        for m in belief.candidates:
            m = int(m)
            if not math.isfinite(dist[m]):
                continue
            q = sum(
                p * self.value(belief.observe_mask(m, mask))
                for p, mask in outcome_distribution(belief, m)
                if p > 0
            )
            out[m] = float(dist[m]) + q
        if not out:
            raise PolicyError("no node worth visiting can be reached by walking")
        return out


def _start_belief_value(dp: _WalkDP) -> float:
    inst = dp.instance
    prior = Belief.prior(inst)
    return sum(
        p * dp.value(prior.observe_mask(inst.start, mask))
        for p, mask in outcome_distribution(prior, inst.start)
        if p > 0
    )


def solve_walk(instance: Instance, *, max_states: int = 200_000) -> WalkSolution:
    """Exact expected cost of the Bayes-optimal policy under the ``walk`` movement model.

    The hunt starts with the free observation of the start node, as everywhere in sh_opt.

    Raises
    ------
    PolicyError
        If more than ``max_states`` belief states are needed.
    """
    dp = _WalkDP(instance, max_states)
    return WalkSolution(expected_cost=_start_belief_value(dp), n_states=len(dp.memo))
