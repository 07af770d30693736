"""The paper's exhaustive Bayesian search (Algorithm 5 of the appendix), done exactly and fast.

At every step the policy takes the open-loop order of the remaining nodes with the least
expected travel cost under the current posterior and goes to its first node. Objects are
independent, so the probability that the hunt is unfinished after the nodes of a set ``S`` have
been visited depends only on ``S``:

.. math::

    Q(S) = 1 - \\prod_{o \\text{ unfound}} \\;
           \\sum_{j:\\, j \\cap S \\neq \\emptyset} P(X_o = j \\mid \\tau),

and the expected cost of an order :math:`(n_1, \\dots, n_m)` from the current node :math:`n_0`
is :math:`\\sum_t e_{n_{t-1} n_t} \\, Q(\\{n_1, \\dots, n_{t-1}\\})`. The best order is therefore a
Held–Karp dynamic programme over subsets of the candidate nodes (those with positive posterior;
a zero-probability node never lowers the cost, by the triangle inequality of shortest paths):

.. math::

    G(S, v) = \\min_{w \\notin S} \\; Q(S)\\, e_{v w} + G(S \\cup \\{w\\}, w), \\qquad G(C, v) = 0.

The value of first node ``a`` is :math:`e_{n_0 a} + G(\\{a\\}, a)`; the choice among first nodes
uses :func:`~sh_opt.policies.base.select` (relative ties 1e-9, then shorter travel, then node
order). ``bayes-open-loop-brute`` computes the same first-node values literally as the paper's
pseudocode does (every permutation x every arrangement) for tests and benchmarks. See
``formulations/bayes_open_loop.md``.
"""

from __future__ import annotations

import itertools
from typing import NamedTuple

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from .base import Policy, register, select

__all__ = [
    "ENGINES",
    "LivePlacements",
    "OpenLoop",
    "BayesOpenLoop",
    "BayesOpenLoopBrute",
    "unfinished_probabilities",
    "open_loop_values",
    "brute_force_values",
    "MAX_NODES_HINT",
]


ENGINES = ("numba", "numpy")

#: The end of the refusal of too many candidate nodes: the Python advice (``max_nodes`` is a
#: keyword of the policy); a command line that has no such option rewrites it
#: (:func:`sh_opt.cli.simulate.cli_reason`).
MAX_NODES_HINT = "raise max_nodes if you mean it"


class LivePlacements(NamedTuple):
    """Input of the ``Q[S]`` kernel: the live placements of the unfound objects.

    Attributes
    ----------
    cols
        ``int64``, the column (0..n_objects-1 among the unfound objects) of each placement.
    masks
        ``int64``, the placement's nodes as a bitmask over the candidate nodes.
    probs
        ``float64``, the placement's posterior probability.
    n_objects
        Number of unfound objects.
    n_candidates
        Number of candidate nodes ``m`` (``Q`` has ``2**m`` entries).
    """

    cols: np.ndarray
    masks: np.ndarray
    probs: np.ndarray
    n_objects: int
    n_candidates: int


class OpenLoop(NamedTuple):
    """Input of the Held–Karp kernel over the candidate nodes.

    Attributes
    ----------
    q
        ``(2**m,)``: probability that the hunt is unfinished after visiting ``S``.
    e
        ``(m, m)``: travel costs among the candidates (C-contiguous).
    first
        ``(m,)``: travel cost from the current node to each candidate.
    """

    q: np.ndarray
    e: np.ndarray
    first: np.ndarray


def _local_masks(belief: Belief, cand: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Live placements of the unfound objects: object column, mask over ``cand``, posterior."""
    t = belief.instance.tables
    post = belief.placement_posterior
    pos = {int(n): i for i, n in enumerate(cand)}
    cols = {k: c for c, k in enumerate(belief.unfound)}
    col, mask, prob = [], [], []
    for j in np.flatnonzero(post > 0):
        bits = t.mask[j]
        local = 0
        n = 0
        while bits >> n:
            if bits >> n & 1:
                local |= 1 << pos[n]  # every node of a live placement is a candidate
            n += 1
        col.append(cols[int(t.obj[j])])
        mask.append(local)
        prob.append(post[j])
    return (np.asarray(col, dtype=np.int64), np.asarray(mask, dtype=np.int64),
            np.asarray(prob, dtype=float))


def _check_engine(engine: str) -> str:
    if engine not in ENGINES:
        raise ValueError(f"engine={engine!r} not understood; expected one of {', '.join(ENGINES)}")
    return engine


def unfinished_probabilities(belief: Belief, cand: np.ndarray, engine: str = "numba") -> np.ndarray:
    """``Q[S]``: probability that some object is still unfound after visiting ``S`` too.

    Parameters
    ----------
    belief
        The current belief (not done).
    cand
        The candidate nodes (``belief.candidates``); bit ``i`` of ``S`` stands for ``cand[i]``.
    engine
        ``"numba"`` (compiled loops) or ``"numpy"`` (vectorised subset sums); same values.

    Returns
    -------
    numpy.ndarray
        Shape ``(2**len(cand),)``.
    """
    m = len(cand)
    col, mask, prob = _local_masks(belief, cand)
    k = len(belief.unfound)
    if _check_engine(engine) == "numba":
        from . import _bayes_kernels

        return _bayes_kernels.unfinished(LivePlacements(col, mask, prob, k, m))
    # weight of the placements whose node set is exactly T, then the subset sums over T:
    # F[A, o] = P(object o lies inside A) = P(o not seen after visiting the complement of A)
    f = np.zeros((1 << m, k))
    np.add.at(f, (mask, col), prob)
    for i in range(m):
        view = f.reshape(-1, 2, 1 << i, k)
        view[:, 1] += view[:, 0]
    miss = f[::-1]  # row S holds F[C - S]
    seen_all = np.prod(np.clip(1.0 - miss, 0.0, 1.0), axis=1)
    return np.clip(1.0 - seen_all, 0.0, 1.0)


def open_loop_values(belief: Belief, engine: str = "numba") -> tuple[np.ndarray, np.ndarray]:
    """Least expected cost of an open-loop order of the candidates, for each first node.

    Parameters
    ----------
    belief
        The current belief (not done).
    engine
        ``"numba"`` (compiled, the default) or ``"numpy"`` (vectorised by layers of subsets).

    Returns
    -------
    cand : numpy.ndarray
        The candidate nodes.
    values : numpy.ndarray
        ``values[i]``: the least expected cost of the orders that start with ``cand[i]``.
    """
    cand = belief.candidates
    m = len(cand)
    cost = belief.instance.cost
    e = np.ascontiguousarray(cost[np.ix_(cand, cand)])
    first = np.ascontiguousarray(cost[belief.node, cand])
    if m == 1:
        return cand, first
    q = unfinished_probabilities(belief, cand, engine)
    if engine == "numba":
        from . import _bayes_kernels

        return cand, _bayes_kernels.first_node_values(OpenLoop(q, e, first))
    full = (1 << m) - 1
    g = np.full((1 << m, m), np.inf)
    g[full] = 0.0
    subsets = np.arange(1 << m, dtype=np.int64)
    size = np.zeros(1 << m, dtype=np.int64)
    for i in range(m):
        size += (subsets >> i) & 1
    for c in range(m - 1, 0, -1):
        layer = subsets[size == c]
        for w in range(m):
            sel = layer[(layer >> w) & 1 == 0]
            nxt = g[sel | (1 << w), w]
            g[sel] = np.minimum(g[sel], q[sel][:, None] * e[:, w][None, :] + nxt[:, None])
    singles = 1 << np.arange(m)
    return cand, first + g[singles, np.arange(m)]


def brute_force_values(
    belief: Belief, over: str = "candidates"
) -> tuple[np.ndarray, np.ndarray]:
    """The same first-node values as :func:`open_loop_values`, as in the paper's pseudocode.

    Every permutation of the nodes, and for each the expected cost over every arrangement of
    the unfound objects (weighted by its posterior probability) of following the permutation
    until the last object is seen. Exponential; for tests and benchmarks.

    Parameters
    ----------
    belief
        The current belief (not done).
    over
        ``"candidates"`` (default): permute the nodes with positive posterior, as the DP does;
        ``"unvisited"``: permute every unvisited node, as the paper's pseudocode does (the
        least value is the same, by the triangle inequality; values of the candidates too).
    """
    inst = belief.instance
    t = inst.tables
    if over == "candidates":
        cand = [int(n) for n in belief.candidates]
    elif over == "unvisited":
        cand = [n for n in range(inst.n_nodes) if not belief.is_visited(n) and n != belief.node]
    else:
        raise ValueError(f"over={over!r} not understood; expected 'candidates' or 'unvisited'")
    cost = inst.cost
    per_object = []
    for k in belief.unfound:
        post = belief.posterior(k)
        lo = int(t.first[k])
        per_object.append([(t.mask[lo + j], float(p)) for j, p in enumerate(post) if p > 0])
    arrangements = []
    for combo in itertools.product(*per_object):
        p = 1.0
        for _, pj in combo:
            p *= pj
        arrangements.append(([mask for mask, _ in combo], p))
    best = {n: np.inf for n in cand}
    for path in itertools.permutations(cand):
        expected = 0.0
        for masks, p in arrangements:
            expected += p * _compute_cost(cost, belief.node, path, masks)
        if expected < best[path[0]]:
            best[path[0]] = expected
    return np.asarray(cand, dtype=np.int64), np.array([best[n] for n in cand])


def _compute_cost(cost: np.ndarray, start: int, path: tuple[int, ...], masks: list[int]) -> float:
    """Travel cost of following ``path`` until every placement in ``masks`` has been seen."""
    total = 0.0
    here = start
    left = list(masks)
    for n in path:
        total += cost[here, n]
        here = n
        bit = 1 << n
        left = [mask for mask in left if not mask & bit]
        if not left:
            break
    return total


class _OpenLoop(Policy):
    """Shared choice rule of the DP and brute-force versions."""

    max_nodes_default = 8

    def __init__(self, max_nodes: int | None = None) -> None:
        self.max_nodes = max_nodes

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        limit = self.max_nodes if self.max_nodes is not None else self.max_nodes_default
        m = len(instance.support - {instance.start})
        if m > limit:
            raise PolicyError(
                f"policy {self.name!r}: {m} candidate nodes on {instance.name or 'the instance'!r}"
                f" exceed max_nodes={limit} ({self._growth(m)}); {MAX_NODES_HINT}"
            )

    def choose(self, belief: Belief) -> int:
        cand, values = self._values(belief)
        return select(cand, values, belief.instance.cost[belief.node, cand])

    def info(self) -> dict:
        return {"method": "exact open-loop re-planning"}


@register
class BayesOpenLoop(_OpenLoop):
    """Exhaustive Bayesian search (the paper's Algorithm 5) by a Held–Karp DP over subsets.

    .. math:: n_{t+1} = \\text{first node of} \\arg\\min_{\\pi}
              \\sum_t e_{\\pi_{t-1} \\pi_t} \\, Q(\\{\\pi_1, \\dots, \\pi_{t-1}\\})

    Ties: relative 1e-9, then shorter travel, then node order. Time ``O(2^m m^2)`` and memory
    ``O(2^m m)`` for ``m`` candidate nodes, at most ``max_nodes`` (default 20, a 168 MB table).

    Parameters
    ----------
    max_nodes
        Largest number of candidate nodes accepted (checked in :meth:`prepare`).
    engine
        ``"numba"`` (compiled DP, default) or ``"numpy"`` (vectorised DP); same decisions.
    """

    name = "bayes-open-loop"
    max_nodes_default = 20

    def __init__(self, max_nodes: int | None = None, engine: str = "numba") -> None:
        super().__init__(max_nodes)
        self.engine = _check_engine(engine)

    @staticmethod
    def _growth(m: int) -> str:
        return f"the DP table has 2^{m} x {m} entries"

    def _values(self, belief: Belief) -> tuple[np.ndarray, np.ndarray]:
        return open_loop_values(belief, self.engine)


@register
class BayesOpenLoopBrute(_OpenLoop):
    """The paper's exhaustive Bayesian search verbatim: permutations x arrangements.

    Same choices as ``bayes-open-loop``; exponential in time (``m!`` orders), so at most
    ``max_nodes`` (default 8) candidate nodes. For tests and benchmarks; a reference
    policy, so not part of ``all``.
    """

    name = "bayes-open-loop-brute"
    reference = True
    max_nodes_default = 8

    @staticmethod
    def _growth(m: int) -> str:
        return f"{m}! permutations per decision"

    @staticmethod
    def _values(belief: Belief) -> tuple[np.ndarray, np.ndarray]:
        return brute_force_values(belief)
