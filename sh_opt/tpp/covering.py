"""The offline optimum of a hunt as a TPP: the covering path (generalised TSP path).

With the arrangement fixed, object ``o`` is revealed by visiting any node of its group
``G_o``. The shortest route from the start that reveals every object is an uncapacitated
TPP with zero prices: each group is a product with demand 1 offered (quantity 1, price 0) by
the nodes of the group. :func:`covering_path` solves it with the TPP branch-and-cut of
:mod:`sh_opt.tpp._milp`, exactly, or to a time limit with a certified lower bound.

On a metric (``Instance.cost`` is the metric closure) visiting only group nodes, each at
most once, loses nothing, so only the start and the group nodes enter the MILP.
It registers itself as the fallback covering solver of :mod:`sh_opt.routing`, used by the
``offline-optimal`` policy where the exact DP is too big.
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np

from .solver import SolveStatus, _integral

__all__ = ["CoveringResult", "covering_path"]


@dataclass(frozen=True)
class CoveringResult:
    """A covering route with its certificate.

    Attributes
    ----------
    order : tuple of int
        Nodes in visiting order (indices of the input matrix), starting at ``start``; a
        closed route returns to the start after ``order[-1]``.
    cost : float
        Route cost under the input matrix.
    lower_bound : float
        Proven lower bound (equals ``cost`` when optimal).
    status : SolveStatus
        ``OPTIMAL`` or ``TIME_LIMIT``.
    runtime_s : float
        Wall time (``solve_time_s`` is its deprecated alias).
    """

    order: tuple[int, ...]
    cost: float
    lower_bound: float
    status: SolveStatus
    runtime_s: float

    @property
    def solve_time_s(self) -> float:
        """Deprecated alias of :attr:`runtime_s` (kept for one release)."""
        import warnings

        warnings.warn("CoveringResult.solve_time_s is deprecated; use runtime_s",
                      DeprecationWarning, stacklevel=2)
        return self.runtime_s

    @property
    def optimal(self) -> bool:
        """Whether :attr:`cost` is proven minimal."""
        return self.status == SolveStatus.OPTIMAL


def covering_path(
    cost_matrix: np.ndarray,
    start: int,
    groups: Iterable[Iterable[int]],
    *,
    open: bool = True,  # noqa: A002 - the name the brief and the routing hook use
    time_limit: float | None = None,
    connectivity: str = "cuts",
    tree: str = "highs",
) -> CoveringResult:
    """Shortest route from ``start`` visiting at least one node of every group.

    Parameters
    ----------
    cost_matrix : numpy.ndarray
        Symmetric ``(n, n)`` costs with the triangle inequality (e.g. ``Instance.cost``).
    start : int
        Start node; a group containing it is covered for free.
    groups : iterable of iterables of int
        Node sets to cover.
    open : bool
        Open path (the hunt; default) or closed tour back to the start.
    time_limit : float, optional
        Seconds; on expiry the best route is returned with a certified lower bound.
    connectivity : str
        As in :func:`sh_opt.tpp.solve`; default ``"cuts"`` (see ``formulations/tpp.md``).
    tree : str
        As in :func:`sh_opt.tpp.solve`; default ``"highs"`` here (HiGHS's MILP): the
        covering TPPs are uncapacitated TSP-like paths, on which our tree was not measured
        to pay (``formulations/tpp.md``).

    Raises
    ------
    ValueError
        For an empty group, a node out of range, an asymmetric or non-finite matrix.
    """
    from ._milp import solve_arrays

    c = np.asarray(cost_matrix, dtype=float)
    n = len(c)
    if c.ndim != 2 or c.shape != (n, n):
        raise ValueError(f"cost matrix has shape {c.shape}, expected (n, n)")
    if not 0 <= start < n:
        raise ValueError(f"start node {start} is not in 0..{n - 1}")
    gs = [frozenset(int(v) for v in g) for g in groups]
    for i, g in enumerate(gs):
        if not g:
            raise ValueError(f"group {i} has no node: it can never be covered")
        bad = [v for v in g if not 0 <= v < n]
        if bad:
            raise ValueError(f"group {i}: node {bad[0]} is not in 0..{n - 1}")
    todo = sorted({g for g in gs if start not in g}, key=sorted)
    nodes = [start] + sorted(set().union(*todo) - {start}) if todo else [start]
    sub = c[np.ix_(nodes, nodes)]
    if not np.all(np.isfinite(sub)) or np.any(sub < 0):
        raise ValueError("the costs between the start and the group nodes must be finite, >= 0")
    if not np.allclose(sub, sub.T, rtol=1e-12, atol=1e-12):
        raise ValueError("covering_path needs a symmetric cost matrix (an undirected map)")
    if not todo:
        return CoveringResult((start,), 0.0, 0.0, SolveStatus.OPTIMAL, 0.0)
    pos = {v: i for i, v in enumerate(nodes)}
    q = np.zeros((len(nodes), len(todo)), dtype=np.int64)
    for k, g in enumerate(todo):
        for v in g:
            q[pos[v], k] = 1
    price = np.where(q > 0, 0.0, np.inf)
    raw = solve_arrays(sub, 0, price, q, np.ones(len(todo), dtype=np.int64), open_path=open,
                       time_limit=time_limit, integral=_integral(sub), connectivity=connectivity,
                       tree=tree)
    order = tuple(nodes[i] for i in raw.route)
    legs = zip(order[:-1], order[1:], strict=True)
    cost = math.fsum(c[a, b] for a, b in legs) + (c[order[-1], start] if not open else 0.0)
    status = SolveStatus.OPTIMAL if raw.status == "OPTIMAL" else SolveStatus.TIME_LIMIT
    lb = cost if status == SolveStatus.OPTIMAL else min(raw.lower_bound, cost)
    return CoveringResult(order, cost, lb, status, raw.runtime_s)


def _routing_solver(cost, start, groups, *, time_limit: float | None = None,
                    time_limit_s: float | None = None, **_):
    """Adapter to :mod:`sh_opt.routing`'s covering-solver hook (returns a PathResult)."""
    from ..routing import PathResult, RoutingError

    limit = time_limit if time_limit is not None else time_limit_s
    try:
        res = covering_path(cost, start, groups, open=True, time_limit=limit)
    except ValueError as err:  # e.g. a one-way map: the routing hook's error type
        raise RoutingError(f"covering solver 'tpp-milp': {err}") from err
    return PathResult(res.order, res.cost, "tpp-milp", res.optimal, res.runtime_s)
