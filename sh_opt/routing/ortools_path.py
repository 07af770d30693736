"""OR-Tools routing for open paths too large for Held–Karp (the one module that imports it).

The model (see ``formulations/salesman_offline.md``): one vehicle that starts at the start
node and ends at a dummy node ``d``; the arc costs are the original costs scaled to integers,
and every arc into ``d`` costs 0, so the closed route ``start -> ... -> d`` is an open path
that ends wherever it is cheapest. OR-Tools needs integer arc costs: a float cost would be
truncated, and costs below 1 would all become 0, making every order "optimal". We therefore
multiply by :func:`cost_scale` and round, register the integer matrix with
``RegisterTransitMatrix`` (no Python callback, so no per-arc call into Python), build a first
solution with ``PATH_CHEAPEST_ARC`` and improve it by guided local search, which never stops
by itself, so it always runs under a time limit. The reported cost is recomputed from the
original float costs.
"""

from __future__ import annotations

import time
from collections.abc import Iterable

import numpy as np

from .path import PathResult, RoutingError, _infeasible, check_problem, path_cost

__all__ = ["SCALE_TARGET", "cost_scale", "integer_costs", "ortools_path"]

SCALE_TARGET = 10**9
"""The largest arc cost is scaled to this integer (relative rounding error <= 5e-10 per arc).

With at most ``10**9`` per arc, a route of up to 10**9 arcs still fits in int64."""


def cost_scale(sub: np.ndarray) -> float:
    """Factor that maps the largest finite cost of ``sub`` to :data:`SCALE_TARGET`."""
    finite = sub[np.isfinite(sub)]
    top = float(finite.max()) if finite.size else 0.0
    return SCALE_TARGET / top if top > 0 else 1.0


def integer_costs(sub: np.ndarray, scale: float) -> np.ndarray:
    """``round(sub * scale)`` as int64; infinite costs become an arc cost OR-Tools never uses.

    Raises
    ------
    RoutingError
        If a scaled cost does not fit in int64.
    """
    scaled = np.rint(np.where(np.isfinite(sub), sub, 0.0) * scale)
    if scaled.size and scaled.max() > 2**62:
        raise RoutingError(f"costs scaled by {scale!r} do not fit in 64-bit integers")
    out = scaled.astype(np.int64)
    out[~np.isfinite(sub)] = _BIG
    return out


_BIG = 2**50  # an arc cost far above any real route (OR-Tools adds with saturation)


def ortools_path(
    cost: np.ndarray,
    start: int,
    nodes: Iterable[int],
    *,
    time_limit_s: float = 1.0,
    scale: float | None = None,
    solution_limit: int | None = None,
) -> PathResult:
    """A short open path from ``start`` through ``nodes`` by OR-Tools (not proven optimal).

    Parameters
    ----------
    cost
        ``(n, n)`` cost matrix.
    start
        Start node index.
    nodes
        Nodes to visit (the start is ignored if listed).
    time_limit_s
        Time limit of the guided local search, in seconds (> 0).
    scale
        Factor applied to the costs before rounding to integers; by default
        :func:`cost_scale` (the largest arc becomes :data:`SCALE_TARGET`).
    solution_limit
        Also stop after this many solutions. The search is then reproducible (the same
        path on any machine) as long as the time limit is not reached first; with the time
        limit alone the path depends on the machine's speed and load. 200 solutions took
        0.18 s at 20 nodes, 1.1 s at 50 and 4.0 s at 100 (``benchmarks/bench_tsp.py``).

    Returns
    -------
    PathResult
        ``method="or-tools"``, ``optimal=False`` (``True`` only for a single node, where there
        is one path), ``cost`` in the original float costs.
    """
    if not time_limit_s > 0:
        raise ValueError(f"time_limit_s={time_limit_s!r} not understood; expected > 0 seconds")
    from ortools.constraint_solver import pywrapcp, routing_enums_pb2

    if solution_limit is not None and not solution_limit >= 1:
        raise ValueError(f"solution_limit={solution_limit!r} not understood; expected >= 1")
    t0 = time.perf_counter()
    c, start, nodes = check_problem(cost, start, nodes)
    local = [start, *nodes]
    m = len(local)
    if m == 1:
        return PathResult((start,), 0.0, "or-tools", True, time.perf_counter() - t0)
    sub = c[np.ix_(local, local)]
    factor = cost_scale(sub) if scale is None else float(scale)
    if not factor > 0:
        raise ValueError(f"scale={scale!r} not understood; expected > 0")
    arcs = np.zeros((m + 1, m + 1), dtype=np.int64)  # row/column m: the dummy end
    arcs[:m, :m] = integer_costs(sub, factor)
    manager = pywrapcp.RoutingIndexManager(m + 1, 1, [0], [m])
    routing = pywrapcp.RoutingModel(manager)
    transit = routing.RegisterTransitMatrix(arcs.tolist())
    routing.SetArcCostEvaluatorOfAllVehicles(transit)
    params = pywrapcp.DefaultRoutingSearchParameters()
    params.first_solution_strategy = routing_enums_pb2.FirstSolutionStrategy.PATH_CHEAPEST_ARC
    params.local_search_metaheuristic = (
        routing_enums_pb2.LocalSearchMetaheuristic.GUIDED_LOCAL_SEARCH
    )
    params.time_limit.FromMilliseconds(max(1, round(time_limit_s * 1000)))
    if solution_limit is not None:
        params.solution_limit = int(solution_limit)
    solution = routing.SolveWithParameters(params)
    if solution is None:
        raise RoutingError(f"OR-Tools found no path from node {start} through {list(nodes)}")
    order = []
    index = routing.Start(0)
    while not routing.IsEnd(index):
        order.append(local[manager.IndexToNode(index)])
        index = solution.Value(routing.NextVar(index))
    order_t = tuple(order)
    value = path_cost(c, order_t)
    if not np.isfinite(value):
        raise _infeasible(start, nodes)
    return PathResult(order_t, value, "or-tools", m <= 2, time.perf_counter() - t0)
