"""Shortest open paths: from a start node through every node of a given set, ending anywhere.

Two solvers behind one front door, :func:`open_path`:

``held-karp``
    the exact dynamic programme over subsets (:func:`held_karp_path`), vectorised with numpy;
    time :math:`O(2^m m^2)` and memory :math:`O(2^m m)` for :math:`m` nodes, so it is used up
    to :data:`EXACT_MAX_NODES` nodes (measured with ``benchmarks/bench_tsp.py``);
``or-tools``
    OR-Tools routing with guided local search under a time limit
    (:func:`sh_opt.routing.ortools_path.ortools_path`), a good path without a proof of optimality.

Every answer is a :class:`PathResult` that says which method produced it and whether it is
proven optimal. Costs may be asymmetric and need not satisfy the triangle inequality (the
path visits each node exactly once in the order found; on the metric closure
``Instance.cost`` that is the same as "at least once").

Examples
--------
>>> import numpy as np
>>> cost = np.array([[0, 1, 5], [1, 0, 1], [5, 1, 0]], dtype=float)
>>> r = open_path(cost, 0, [1, 2])
>>> r.order, r.cost, r.method, r.optimal
((0, 1, 2), 2.0, 'held-karp', True)
"""

from __future__ import annotations

import itertools
import math
import time
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from ..errors import ShOptError

__all__ = [
    "EXACT_MAX_NODES",
    "HELD_KARP_LIMIT",
    "PathResult",
    "RoutingError",
    "brute_force_path",
    "held_karp_path",
    "open_path",
    "path_cost",
]

EXACT_MAX_NODES = 18
"""Default largest node set (start excluded) solved exactly by :func:`open_path`.

The rule: exact while Held–Karp is faster than OR-Tools' default 1 s time limit. Measured with
``benchmarks/bench_tsp.py`` on the 2-core development machine (two runs, under varying load
from other jobs): 0.12 s at 16 nodes, 0.29-0.47 s at 18, 0.52-1.1 s at 19, 1.6-1.7 s at 20.
"""

HELD_KARP_LIMIT = 22
"""Hard limit of :func:`held_karp_path`: its table holds ``2**m * m`` floats (740 MB at 22)."""

METHODS = ("auto", "held-karp", "or-tools")


class RoutingError(ShOptError, ValueError):
    """A path problem is malformed or infeasible (bad node, negative cost, unreachable node)."""


@dataclass(frozen=True, repr=False)
class PathResult:
    """An open path and how it was obtained.

    Attributes
    ----------
    order
        The nodes in visiting order, starting with the start node.
    cost
        Sum of the original (float) arc costs along ``order``.
    method
        ``"held-karp"``, ``"or-tools"``, ``"covering-dp"``, ``"brute-force"`` or the name of
        a registered covering solver.
    optimal
        Whether ``cost`` is proven minimal.
    runtime_s
        Wall time of the solve (``solve_time_s`` is its deprecated old name).
    """

    order: tuple[int, ...]
    cost: float
    method: str
    optimal: bool
    runtime_s: float = 0.0

    def __post_init__(self) -> None:
        if not self.order:
            raise ValueError("a path has at least its start node")
        if not self.cost >= 0:  # also rejects NaN
            raise ValueError(f"path cost {self.cost!r} is not a non-negative number")
        if self.runtime_s < 0:
            raise ValueError(f"runtime_s {self.runtime_s!r} < 0 not understood")

    @property
    def solve_time_s(self) -> float:
        """Deprecated name of :attr:`runtime_s` (kept for one release)."""
        warnings.warn("PathResult.solve_time_s is deprecated; use runtime_s",
                      DeprecationWarning, stacklevel=2)
        return self.runtime_s

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types, the names of ``formulations/vocabulary.md``."""
        return {"order": [int(n) for n in self.order], "cost": float(self.cost),
                "method": self.method, "optimal": bool(self.optimal),
                "runtime_s": float(self.runtime_s)}

    def __repr__(self) -> str:
        order = self.order if len(self.order) <= 8 else (*self.order[:7], "...")
        shown = "(" + ", ".join(str(n) for n in order) + ")"
        return (f"PathResult(cost={self.cost:.6g}, order={shown}, method={self.method!r}, "
                f"optimal={self.optimal}, runtime_s={self.runtime_s:.3g})")

    @property
    def start(self) -> int:
        """The start node."""
        return self.order[0]

    @property
    def visits(self) -> tuple[int, ...]:
        """The nodes after the start, in visiting order."""
        return self.order[1:]


def path_cost(cost: np.ndarray, order: Sequence[int]) -> float:
    """Sum of ``cost[a, b]`` over consecutive nodes of ``order`` (exact float sum)."""
    return math.fsum(float(cost[a, b]) for a, b in itertools.pairwise(order))


def check_problem(
    cost: np.ndarray | Sequence[Sequence[float]], start: int, nodes: Iterable[int]
) -> tuple[np.ndarray, int, tuple[int, ...]]:
    """Validate a path problem; return the matrix, the start and the nodes to visit.

    The start is dropped from ``nodes`` if listed (the path begins there anyway).

    Raises
    ------
    RoutingError
        If the matrix is not square, a node is out of range or listed twice, or a cost among
        the start and the nodes is NaN or negative.
    """
    c = np.asarray(cost, dtype=float)
    if c.ndim != 2 or c.shape[0] != c.shape[1]:
        raise RoutingError(f"cost matrix must be square, got shape {c.shape}")
    n = c.shape[0]
    start = _node(start, n, "start")
    seen: list[int] = []
    for v in nodes:
        v = _node(v, n, "node")
        if v in seen:
            raise RoutingError(f"node {v} is listed twice")
        if v != start:
            seen.append(v)
    local = [start, *seen]
    sub = c[np.ix_(local, local)]
    bad = np.argwhere(np.isnan(sub) | (sub < 0))
    if len(bad):
        a, b = (local[i] for i in bad[0])
        raise RoutingError(f"cost[{a}, {b}] = {float(c[a, b])!r} is not a non-negative number")
    return c, start, tuple(seen)


def _node(v: object, n: int, what: str) -> int:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 0 <= v < n:
        raise RoutingError(f"{what} {v!r} is not a node index in 0..{n - 1}")
    return int(v)


def _infeasible(start: int, nodes: Sequence[int]) -> RoutingError:
    return RoutingError(
        f"no finite path from node {start} through nodes {list(nodes)} (some cost is infinite)"
    )


def held_karp_path(
    cost: np.ndarray | Sequence[Sequence[float]], start: int, nodes: Iterable[int]
) -> PathResult:
    """Exact shortest open path from ``start`` through ``nodes`` (Held–Karp DP).

    ``D[S, j]`` is the least cost of a path that leaves ``start``, visits exactly the node set
    ``S`` and ends at ``j`` in ``S``:
    ``D[{j}, j] = c[start, j]`` and ``D[S, j] = min_{i in S - {j}} D[S - {j}, i] + c[i, j]``;
    the answer is ``min_j D[N, j]``. Layers of equal ``|S|`` are computed at once with numpy;
    the path is recovered by re-evaluating the minimising predecessor (no parent table).
    Ties (exactly equal sums) go to the path whose last node has the lowest position in
    ``nodes``, then the lowest second-to-last node, and so on back to the start: the least
    path compared from its end (``tests/policies/test_tie_rules.py``).

    Parameters
    ----------
    cost
        ``(n, n)`` cost matrix (asymmetric and non-metric allowed, ``inf`` = no arc).
    start
        Start node index.
    nodes
        Nodes to visit (the start is ignored if listed).

    Raises
    ------
    RoutingError
        If the input is malformed, has more than :data:`HELD_KARP_LIMIT` nodes, or no finite
        path exists.
    """
    t0 = time.perf_counter()
    c, start, nodes = check_problem(cost, start, nodes)
    m = len(nodes)
    if m > HELD_KARP_LIMIT:
        raise RoutingError(
            f"Held–Karp on {m} nodes needs a 2^{m} x {m} table; the limit is {HELD_KARP_LIMIT} "
            "nodes (use method='or-tools')"
        )
    if m == 0:
        return PathResult((start,), 0.0, "held-karp", True, time.perf_counter() - t0)
    idx = np.array(nodes)
    sub = c[np.ix_(idx, idx)]
    dp = np.full((1 << m, m), np.inf)
    dp[1 << np.arange(m), np.arange(m)] = c[start, idx]
    masks = np.arange(1 << m, dtype=np.int64)
    size = np.zeros(1 << m, dtype=np.int8)
    for b in range(m):
        size += ((masks >> b) & 1).astype(np.int8)
    by_size = np.argsort(size, kind="stable")
    bounds = np.searchsorted(size[by_size], np.arange(m + 2))
    for k in range(2, m + 1):
        layer = by_size[bounds[k] : bounds[k + 1]]
        for j in range(m):
            sets = layer[(layer >> j) & 1 == 1]
            dp[sets, j] = (dp[sets ^ (1 << j)] + sub[:, j]).min(axis=1)
    full = (1 << m) - 1
    j = int(np.argmin(dp[full]))
    if not np.isfinite(dp[full, j]):
        raise _infeasible(start, nodes)
    rev = [j]
    s = full
    while s != 1 << j:
        s ^= 1 << j
        j = int(np.argmin(dp[s] + sub[:, j]))
        rev.append(j)
    order = (start, *(nodes[i] for i in reversed(rev)))
    return PathResult(order, path_cost(c, order), "held-karp", True, time.perf_counter() - t0)


def brute_force_path(
    cost: np.ndarray | Sequence[Sequence[float]], start: int, nodes: Iterable[int]
) -> PathResult:
    """Exact shortest open path by trying every permutation (reference for tests/benchmarks).

    Ties go to the first permutation in lexicographic order of positions in ``nodes``.
    """
    t0 = time.perf_counter()
    c, start, nodes = check_problem(cost, start, nodes)
    best: tuple[int, ...] | None = None
    best_cost = math.inf
    for perm in itertools.permutations(nodes):
        order = (start, *perm)
        value = path_cost(c, order)
        if value < best_cost:
            best, best_cost = order, value
    if best is None:
        raise _infeasible(start, nodes)
    return PathResult(best, best_cost, "brute-force", True, time.perf_counter() - t0)


def open_path(
    cost: np.ndarray | Sequence[Sequence[float]],
    start: int,
    nodes: Iterable[int],
    *,
    method: str = "auto",
    exact_max_nodes: int = EXACT_MAX_NODES,
    time_limit_s: float = 1.0,
    solution_limit: int | None = None,
) -> PathResult:
    """Shortest open path from ``start`` through ``nodes``: exact where fast, OR-Tools beyond.

    Parameters
    ----------
    cost, start, nodes
        As for :func:`held_karp_path`.
    method
        ``"auto"`` (Held–Karp up to ``exact_max_nodes`` nodes, OR-Tools beyond),
        ``"held-karp"`` or ``"or-tools"``.
    exact_max_nodes
        Largest node count solved exactly under ``"auto"``.
    time_limit_s
        OR-Tools time limit in seconds.
    solution_limit
        OR-Tools solution limit (``None``: none), for reproducible paths.

    Returns
    -------
    PathResult
        With ``method`` and ``optimal`` saying how it was found.
    """
    if method not in METHODS:
        raise ValueError(f"unknown path method {method!r}; expected one of {', '.join(METHODS)}")
    c, start, nodes = check_problem(cost, start, nodes)
    if method == "auto":
        method = "held-karp" if len(nodes) <= exact_max_nodes else "or-tools"
    if method == "held-karp":
        return held_karp_path(c, start, nodes)
    from .ortools_path import ortools_path  # OR-Tools stays at the edge

    return ortools_path(
        c, start, nodes, time_limit_s=time_limit_s, solution_limit=solution_limit
    )
