"""``mcts``'s ``plan`` leaf value: a planned order inherited down the tree, scored open loop.

At the root of a search the order is the base policy's planned path (``plan(belief)``, e.g.
``salesman-replan``'s shortest open path through the candidates), improved by at most
``root_passes`` scans of insertion moves on its open-loop expected cost
(:func:`~sh_opt.policies._anytime_kernels.improve_open_loop`, read-only import). A node created
by moving to ``a`` and seeing ``m`` from a node with order ``π`` gets ``π`` without ``a``
and without every node that can no longer show anything; its value is the expected travel cost
of following that order open loop until everything is found
(:func:`~sh_opt.policies._mcts_kernels.plan_cost`, one compiled pass).

Why this estimate. (i) It is the expected cost of a policy that can really be run (follow the
order, stop when done), so every value in the tree is the cost of some policy: the tree
policy down to a leaf, then the leaf's order. (ii) It is consistent with the backups: with
exact chance nodes, the action ``π_1`` from a node with order ``π`` has
``Q(b, π_1) = e + Σ_m p_m V(b ⊕ m) = V(b)`` (the open-loop cost splits by the first outcome),
so a Bellman backup starts at the node's own plan and only goes down when a deviation is
cheaper (``tests/policies/test_mcts_plan.py`` checks both). (iii) It is cheap: no path is
re-planned below the root, where ``open-loop`` (a compiled 2-opt/or-opt path plus insertion
moves per node) took 0.2 s per node at 90 support (cProfile, 30 x 3 hunt) and ``plan`` takes
tens of microseconds. The price: a leaf's order is the root's order with nodes removed, not
re-optimised, so deep in the tree it can be poor; the tree's own deviations make up for it
where the search goes.

A leaf's value depends on the order of the node it was created from, so it is *not* a function
of the leaf's key: the values live in the search tree only (nothing memoised across
decisions except the root's plan, which is a function of the root's key), and with a fresh tree
per decision the decision stays a function of the root's belief key.
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from ._lookahead import MEMO_LIMIT, BeliefView
from .base import Policy

__all__ = ["PlanLeaf", "PASSES_MAX_CANDIDATES"]

#: ``root_passes=None``: two scans of insertion moves up to this many candidates, none beyond.
#: A scan costs about ``candidates^3 x objects``: 0.03 s at 86 candidates x 100 objects, 0.48 s
#: at 155 x 200 (CPU, ``process_time``, load 5 on 2 cores), while it changed the root's
#: open-loop value by 0.9% there at 90 support and 0.1% at 155 x 200.
PASSES_MAX_CANDIDATES = 100


class PlanLeaf:
    """The ``plan`` leaf values of one prepared instance (see the module docstring).

    Parameters
    ----------
    instance
        The instance.
    base
        The prepared base policy; it must have ``plan(belief)`` (e.g. ``salesman-replan``).
    root_passes
        Scans of insertion moves on the root's order (0: the base's path as it is; ``None``:
        2 up to :data:`PASSES_MAX_CANDIDATES` candidates, else 0).
    tour
        A fixed order of the support nodes (the ``salesman`` policy's tour, computed once per
        instance) or ``None``. When given, the root's order starts as this tour restricted to
        the root's candidates instead of the base's path (then the insertion moves).
    """

    def __init__(self, instance: Instance, base: Policy, root_passes: int | None,
                 tour: np.ndarray | None = None) -> None:
        if getattr(base, "plan", None) is None:
            raise PolicyError(f"estimator 'plan' needs a base policy with plan(belief); "
                              f"{base.name!r} has none")
        t = instance.tables
        self.instance = instance
        self.base = base
        self.root_passes = root_passes
        self.cost = np.ascontiguousarray(instance.cost, dtype=float)
        sizes = np.array([len(x) for x in t.node_placements], dtype=np.int64)
        self.np_ptr = np.concatenate([[0], np.cumsum(sizes)]).astype(np.int64)
        self.np_pl = (np.concatenate(t.node_placements).astype(np.int64) if sizes.sum()
                      else np.zeros(0, dtype=np.int64))
        self.pl_obj = np.ascontiguousarray(t.obj, dtype=np.int64)
        self.n_obj = instance.n_objects
        self.tour = None if tour is None else np.asarray(tour, dtype=np.int64)
        self.roots: dict[tuple[int, int, int], tuple[float, np.ndarray]] = {}
        self.count = 0

    def _score(self, belief: Belief, order: np.ndarray) -> tuple[float, np.ndarray]:
        from . import _mcts_kernels as kern

        out = np.empty(len(order), dtype=np.int64)
        unf = np.array(belief.unfound, dtype=np.int64)
        post = belief.placement_posterior
        value, kept = kern.plan_cost(order, belief.node, self.cost, self.np_ptr, self.np_pl,
                                     self.pl_obj, post, unf, self.n_obj, out)
        self.count += 1
        return float(value), out[:kept]

    def root(self, belief: Belief) -> tuple[float, np.ndarray]:
        """Value and order of a search's root: the base's path, improved (a function of the
        key, memoised on it)."""
        hit = self.roots.get(belief.key)
        if hit is not None:
            return hit
        if self.tour is None:
            order = np.asarray(self.base.plan(belief), dtype=np.int64)
        else:
            cand = belief.candidates
            order = self.tour[np.isin(self.tour, cand)]
            order = np.concatenate([order, np.setdiff1d(cand, order)]).astype(np.int64)
        passes = self.root_passes
        if passes is None:
            passes = 2 if len(order) <= PASSES_MAX_CANDIDATES else 0
        if passes > 0 and len(order) > 1:
            from . import _anytime_kernels as akern

            view = BeliefView(belief)
            pos, _ = akern.improve_open_loop(view.positions(order), *view.arrays(),
                                             passes)
            order = view.cand[pos]
        out = self._score(belief, np.ascontiguousarray(order, dtype=np.int64))
        if len(self.roots) >= MEMO_LIMIT:
            self.roots.clear()
        self.roots[belief.key] = out
        return out

    def child(self, belief: Belief, parent_order: np.ndarray) -> tuple[float, np.ndarray]:
        """Value and order of a node created from a node whose order is ``parent_order``."""
        return self._score(belief, parent_order)
