"""The belief state: the one place where Bayes' rule lives.

Objects are placed independently, and an object is seen exactly when the robot stands on a
node of its true placement. After the robot has looked at the nodes of a visited set ``V``,
an object not found yet is known to lie in a placement disjoint from ``V``; Bayes' rule gives
its posterior

.. math::

    P(X_o = j \\mid \\tau) = \\frac{\\pi_{o,j} [\\, j \\cap V = \\emptyset \\,]}
                                   {\\sum_{j'} \\pi_{o,j'} [\\, j' \\cap V = \\emptyset \\,]},

and the probability of seeing it from node ``n`` is the posterior mass of the placements that
contain ``n``. The probability that node ``n`` shows at least one unfound object is
``p_any[n] = 1 - prod_o (1 - P(o visible from n))`` (the paper's :math:`p_t^n`).

Every policy, the simulator, the exact evaluator, the solver and the robot-facing session use
this module; no other module applies Bayes' rule.
"""

from __future__ import annotations

from collections.abc import Iterable, Mapping

import numpy as np

from .errors import ObservationError
from .instance import Instance

__all__ = ["Belief", "mask_posterior", "outcome_distribution"]


class Belief:
    """Posterior over the objects' placements after a sequence of visits.

    A belief is immutable: :meth:`observe` returns a new one. Build the belief at the start of
    a hunt with :meth:`prior` (nothing observed yet, robot at the start node).

    Attributes
    ----------
    instance
        The instance.
    node
        Current node of the robot (index).
    visited
        Bitmask of the nodes observed so far (bit ``n`` for node ``n``).
    found
        Bitmask of the objects found so far (bit ``k`` for object ``k``).
    """

    __slots__ = ("instance", "node", "visited", "found", "_alive", "_post", "_pnode", "_pany")

    def __init__(
        self, instance: Instance, node: int, visited: int, found: int, alive: np.ndarray
    ) -> None:
        self.instance = instance
        self.node = node
        self.visited = visited
        self.found = found
        self._alive = alive
        self._post: np.ndarray | None = None
        self._pnode: np.ndarray | None = None
        self._pany: np.ndarray | None = None

    @classmethod
    def prior(cls, instance: Instance) -> Belief:
        """The belief before anything is observed, robot at the start node."""
        alive = np.ones(len(instance.tables.obj), dtype=bool)
        alive.setflags(write=False)
        return cls(instance, instance.start, 0, 0, alive)

    # ------------------------------------------------------------------ queries
    @property
    def done(self) -> bool:
        """Whether every object has been found."""
        return self.found == (1 << self.instance.n_objects) - 1

    @property
    def unfound(self) -> tuple[int, ...]:
        """Indices of the objects not found yet."""
        return tuple(k for k in range(self.instance.n_objects) if not self.found >> k & 1)

    def is_visited(self, node: int) -> bool:
        """Whether ``node`` has been observed."""
        return bool(self.visited >> node & 1)

    @property
    def placement_posterior(self) -> np.ndarray:
        """Posterior of every placement (flat, see :class:`~sh_opt.instance.PlacementTables`).

        Zero for eliminated placements and for every placement of a found object.
        """
        if self._post is None:
            t = self.instance.tables
            w = np.where(self._alive, t.prob, 0.0)
            mass = np.bincount(t.obj, weights=w, minlength=self.instance.n_objects)
            with np.errstate(invalid="ignore", divide="ignore"):
                post = np.where(self._alive, w / mass[t.obj], 0.0)
            post.setflags(write=False)
            self._post = post
        return self._post

    def posterior(self, obj: int | str) -> np.ndarray:
        """Posterior over the placements of one object (all zero once it is found)."""
        k = self._object(obj)
        t = self.instance.tables
        lo = t.first[k]
        hi = lo + len(self.instance.objects[k].placements)
        return self.placement_posterior[lo:hi]

    @property
    def _pair_prob(self) -> np.ndarray:
        t = self.instance.tables
        p = np.bincount(
            t.entry_pair, weights=self.placement_posterior[t.inc_pl], minlength=len(t.pair_obj)
        )
        return np.minimum(p, 1.0)

    @property
    def node_prob(self) -> np.ndarray:
        """``(n_objects, n_nodes)``: probability that each unfound object is seen from each node."""
        if self._pnode is None:
            inst = self.instance
            t = inst.tables
            out = np.zeros((inst.n_objects, inst.n_nodes))
            out[t.pair_obj, t.pair_node] = self._pair_prob
            out.setflags(write=False)
            self._pnode = out
        return self._pnode

    @property
    def p_any(self) -> np.ndarray:
        """``(n_nodes,)``: probability of seeing at least one unfound object from each node."""
        if self._pany is None:
            inst = self.instance
            t = inst.tables
            with np.errstate(divide="ignore"):
                log_none = np.bincount(
                    t.pair_node, weights=np.log1p(-self._pair_prob), minlength=inst.n_nodes
                )
            p = 0.0 - np.expm1(log_none)  # 0.0 - x keeps +0.0 where nothing is left
            p.setflags(write=False)
            self._pany = p
        return self._pany

    @property
    def candidates(self) -> np.ndarray:
        """Nodes still worth visiting: those with ``p_any > 0``, in node order."""
        return np.flatnonzero(self.p_any > 0)

    def outcome_probs(self, node: int) -> np.ndarray:
        """Probability that each object is found at ``node`` (0 for found objects).

        Objects are independent, so these marginals define the whole outcome distribution.
        """
        t = self.instance.tables
        pls = t.node_placements[node]
        return np.minimum(
            np.bincount(
                t.obj[pls], weights=self.placement_posterior[pls],
                minlength=self.instance.n_objects,
            ),
            1.0,
        )

    @property
    def key(self) -> tuple[int, int, int]:
        """Hashable state ``(node, visited, found)``; equal keys mean equal beliefs."""
        return (self.node, self.visited, self.found)

    # ------------------------------------------------------------------ update
    def observe(self, node: int | str, found: Iterable[int | str] = ()) -> Belief:
        """Bayes' rule: the belief after looking at ``node`` and seeing the objects ``found``.

        The robot is at ``node`` afterwards. Objects not listed are known not to be visible
        from ``node``.

        Raises
        ------
        ObservationError
            If the node or an object is unknown, if an object is reported where its posterior
            probability is 0, or if an unreported object must have been seen there.
        """
        n = self._node(node)
        inst = self.instance
        t = inst.tables
        seen = {self._object(o) for o in found}
        probs = self.outcome_probs(n)
        new_found = self.found
        for k in sorted(seen):
            if self.found >> k & 1:
                if n not in inst.objects[k].support:
                    raise ObservationError(
                        f"object {inst.objects[k].name!r} reported at node {inst.nodes[n]!r}, "
                        "where its probability is 0"
                    )
                continue
            if probs[k] <= 0:
                raise ObservationError(
                    f"object {inst.objects[k].name!r} reported at node {inst.nodes[n]!r}, "
                    "where its posterior probability is 0"
                )
            new_found |= 1 << k
        for k in self.unfound:
            if k not in seen and not _has_alive_elsewhere(self, k, n):
                raise ObservationError(
                    f"object {inst.objects[k].name!r} not reported at node {inst.nodes[n]!r}, "
                    "but it must be there (posterior probability 1)"
                )
        alive = self._alive.copy()
        alive[t.node_placements[n]] = False
        for k in seen:
            lo = t.first[k]
            alive[lo : lo + len(inst.objects[k].placements)] = False
        alive.setflags(write=False)
        return Belief(inst, n, self.visited | (1 << n), new_found, alive)

    def observe_mask(self, node: int, found_mask: int) -> Belief:
        """Fast :meth:`observe` for trusted callers (simulator, evaluator): no checks.

        ``found_mask`` is the bitmask of the objects seen at ``node``; it must be consistent.
        """
        inst = self.instance
        t = inst.tables
        alive = self._alive.copy()
        alive[t.node_placements[node]] = False
        new = found_mask & ~self.found
        k = 0
        while new >> k:
            if new >> k & 1:
                lo = t.first[k]
                alive[lo : lo + len(inst.objects[k].placements)] = False
            k += 1
        alive.setflags(write=False)
        return Belief(inst, node, self.visited | (1 << node), self.found | found_mask, alive)

    # ------------------------------------------------------------------ helpers
    def _node(self, node: int | str) -> int:
        return _lookup(node, self.instance.node_index, "node")

    def _object(self, obj: int | str) -> int:
        return _lookup(obj, self.instance.object_index, "object")

    def __repr__(self) -> str:
        inst = self.instance
        seen = [inst.nodes[n] for n in range(inst.n_nodes) if self.visited >> n & 1]
        found = [inst.objects[k].name for k in range(inst.n_objects) if self.found >> k & 1]
        return f"Belief(node={inst.nodes[self.node]!r}, visited={seen}, found={found})"


def _lookup(value: int | str, index: Mapping[str, int], kind: str) -> int:
    """The index of a node or object given by name or by index (a bool is neither)."""
    if isinstance(value, str):
        if value in index:
            return index[value]
    elif (isinstance(value, (int, np.integer)) and not isinstance(value, bool)
          and 0 <= value < len(index)):
        return int(value)
    raise ObservationError(f"unknown {kind} {value!r}")


def _has_alive_elsewhere(belief: Belief, k: int, node: int) -> bool:
    """Whether object ``k`` has a live placement that does not contain ``node``."""
    t = belief.instance.tables
    lo = t.first[k]
    hi = lo + len(belief.instance.objects[k].placements)
    bit = 1 << node
    return any(belief._alive[j] and not (t.mask[j] & bit) for j in range(lo, hi))


def outcome_distribution(belief: Belief, node: int) -> list[tuple[float, int]]:
    """All observation outcomes at ``node`` with their probabilities.

    Returns
    -------
    list of (probability, found_mask)
        One entry per subset of the objects that may be seen at ``node``; the probabilities
        sum to 1. ``found_mask`` is the bitmask of the objects seen.
    """
    q = belief.outcome_probs(node)
    outcomes: list[tuple[float, int]] = [(1.0, 0)]
    for k in np.flatnonzero(q > 0):
        qk = float(q[k])
        bit = 1 << int(k)
        if qk >= 1.0 or not _has_alive_elsewhere(belief, int(k), node):
            # certain (also when rounding leaves qk a hair below 1)
            outcomes = [(p, m | bit) for p, m in outcomes]
        else:
            outcomes = [(p * qk, m | bit) for p, m in outcomes] + [
                (p * (1 - qk), m) for p, m in outcomes
            ]
    return outcomes


# ---------------------------------------------------------------------- compiled-kernel form
def mask_posterior(
    pl_obj: np.ndarray,
    pl_prob: np.ndarray,
    pl_mask: np.ndarray,
    visited: int,
    found: int,
    mass: np.ndarray,
    out: np.ndarray,
) -> None:
    """Bayes' rule on bitmasks, for compiled kernels (the exact solver, :mod:`sh_opt.exact`).

    The same rule as :attr:`Belief.placement_posterior`, written in the subset of Python that
    ``numba.njit`` compiles (the solver compiles it; this module does not import numba).

    Parameters
    ----------
    pl_obj, pl_prob, pl_mask : numpy.ndarray
        Object index, prior probability and node bitmask (``int64``) of every placement.
    visited : int
        Bitmask of the observed nodes (same bit numbering as ``pl_mask``).
    found : int
        Bitmask of the found objects.
    mass : numpy.ndarray
        Scratch, one float per object (overwritten).
    out : numpy.ndarray
        Receives the posterior of every placement: 0 for eliminated placements and for every
        placement of a found object.
    """
    mass[:] = 0.0
    for j in range(len(pl_obj)):
        k = pl_obj[j]
        if (found >> k) & 1 or (pl_mask[j] & visited) != 0:
            out[j] = 0.0
        else:
            out[j] = pl_prob[j]
            mass[k] += pl_prob[j]
    for j in range(len(pl_obj)):
        if out[j] > 0.0:
            out[j] = out[j] / mass[pl_obj[j]]
