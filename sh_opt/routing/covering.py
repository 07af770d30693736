"""Covering paths: the shortest open path that reveals every object of a fixed arrangement.

With the arrangement known, object ``o`` is revealed by visiting any node of its true
placement ``G_o`` (a *group*; usually one node, several when the object is visible from
several places). The offline optimum is the shortest open path from the start that visits at
least one node of every group: a covering (group) TSP path, i.e. an uncapacitated travelling
purchaser path with zero prices.

Exact DP (:func:`covering_path`, method ``"dp"``) over states ``(S, v)``: ``S`` the set of
groups covered, ``v`` the last node, ``v`` among the candidate nodes (the union of the groups,
start excluded). On a cost matrix with the triangle inequality (the metric closure
``Instance.cost``) some optimal path adds a new group at every visit, so

    F[S0, start] = 0,    F[S | g(v), v] = min over (S, u) of F[S, u] + c[u, v]
                         for every v with g(v) not inside S,

where ``g(v)`` is the set of groups containing ``v`` and ``S0`` the groups containing the start
(seen for free). ``S`` only grows, so the masks are processed in increasing order. The table
has ``2^k x m`` entries (``k`` groups not covered at the start, ``m`` candidates); above
:data:`COVERING_MAX_STATES` the DP refuses.

Hook for larger instances: :func:`register_covering_solver` adds a named solver (the TPP
MILP of :mod:`sh_opt.tpp` registers itself there); ``method="auto"`` then uses it where the DP
is too big instead of raising :class:`CoveringTooLargeError`.
"""

from __future__ import annotations

import itertools
import math
import time
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from ..instance import Arrangement, Instance
from .path import PathResult, RoutingError, _infeasible, check_problem, path_cost

__all__ = [
    "COVERING_MAX_STATES",
    "CoveringSolver",
    "CoveringTooLargeError",
    "arrangement_groups",
    "brute_force_covering_path",
    "covering_path",
    "covering_fallback",
    "covering_solvers",
    "covering_states",
    "offline_optimal_cost",
    "offline_optimal_path",
    "register_covering_solver",
]

COVERING_MAX_STATES = 1 << 22
"""Largest DP table ``2^k x m`` that :func:`covering_path` builds (about 64 MB of arrays)."""

CoveringSolver = Callable[..., PathResult]
"""``solver(cost, start, groups, **options) -> PathResult`` with ``groups`` a tuple of
frozensets of node indices; the result's ``optimal`` says whether it is certified."""

_SOLVERS: dict[str, tuple[CoveringSolver, bool]] = {}


class CoveringTooLargeError(RoutingError):
    """The covering DP would exceed its table limit and no fallback solver is registered."""


def register_covering_solver(name: str, solver: CoveringSolver, *, fallback: bool = True) -> None:
    """Add a covering solver under ``name`` (``fallback``: use it where the DP is too big).

    Raises
    ------
    ValueError
        If ``name`` is ``"dp"``, ``"auto"`` or already registered.
    """
    if name in ("dp", "auto") or name in _SOLVERS:
        raise ValueError(f"covering solver name {name!r} is reserved or registered twice")
    _SOLVERS[name] = (solver, fallback)


def covering_fallback() -> str | None:
    """Name of the solver that ``method="auto"`` uses where the DP is too big, if any."""
    return next((name for name, (_, fb) in _SOLVERS.items() if fb), None)


def covering_solvers() -> list[str]:
    """Names accepted by ``covering_path(method=...)``."""
    return ["auto", "dp", *_SOLVERS]


def _check_groups(
    cost: np.ndarray, start: int, groups: Iterable[Iterable[int]]
) -> tuple[np.ndarray, int, tuple[frozenset[int], ...], tuple[int, ...]]:
    gs = tuple(frozenset(g) for g in groups)
    for i, g in enumerate(gs):
        if not g:
            raise RoutingError(f"group {i} has no node: it can never be covered")
    cand = sorted(set().union(*gs) - {start}) if gs else []
    c, start, cand_t = check_problem(cost, start, cand)
    return c, start, gs, cand_t


def covering_states(n_groups: int, n_candidates: int) -> int:
    """Size ``2^k x m`` of the DP table for ``k`` uncovered groups and ``m`` candidates."""
    return (1 << n_groups) * n_candidates


def covering_path(
    cost: np.ndarray | Sequence[Sequence[float]],
    start: int,
    groups: Iterable[Iterable[int]],
    *,
    method: str = "auto",
    max_states: int = COVERING_MAX_STATES,
    **options: Any,
) -> PathResult:
    """Shortest open path from ``start`` that visits at least one node of every group.

    Parameters
    ----------
    cost
        ``(n, n)`` costs satisfying the triangle inequality (e.g. ``Instance.cost``); on
        other matrices the DP is optimal only over paths that add a group at every visit.
    start
        Start node; groups containing it are covered at no cost.
    groups
        Node sets; each must be visited at least once.
    method
        ``"auto"`` (the DP, or a registered fallback solver when the DP is too big),
        ``"dp"``, or the name of a registered solver.
    max_states
        Largest DP table allowed.
    **options
        Passed to a registered solver.

    Raises
    ------
    CoveringTooLargeError
        If the DP table would exceed ``max_states`` and no fallback applies.
    RoutingError
        For an empty group, a bad node index, an invalid or infinite cost.
    """
    c, start, gs, cand = _check_groups(cost, start, groups)
    if method not in covering_solvers():
        raise ValueError(
            f"unknown covering method {method!r}; expected one of {', '.join(covering_solvers())}"
        )
    if method in _SOLVERS:
        return _SOLVERS[method][0](c, start, gs, **options)
    k = sum(start not in g for g in gs)
    states = covering_states(k, len(cand))
    if states > max_states:
        fallback = covering_fallback()
        if method == "auto" and fallback is not None:
            return _SOLVERS[fallback][0](c, start, gs, **options)
        raise CoveringTooLargeError(
            f"covering DP needs 2^{k} x {len(cand)} = {states} states ({k} groups not seen at "
            f"the start, {len(cand)} candidate nodes), above max_states={max_states}; "
            "no fallback covering solver is registered (sh_opt.tpp registers the TPP MILP)"
        )
    return _covering_dp(c, start, gs, cand)


def _covering_dp(
    c: np.ndarray, start: int, groups: tuple[frozenset[int], ...], cand: tuple[int, ...]
) -> PathResult:
    t0 = time.perf_counter()
    todo = [g for g in groups if start not in g]
    k, m = len(todo), len(cand)
    if k == 0:
        return PathResult((start,), 0.0, "covering-dp", True, time.perf_counter() - t0)
    cover = np.array([sum(1 << i for i, g in enumerate(todo) if v in g) for v in cand])
    idx = np.array(cand)
    sub = c[np.ix_(idx, idx)]
    full = (1 << k) - 1
    dp = np.full((1 << k, m), np.inf)
    parent = np.full((1 << k, m), -1, dtype=np.int64)  # prev_mask * (m + 1) + prev_pos + 1
    reached = np.zeros(1 << k, dtype=bool)
    reached[0] = True
    cols = np.arange(m)
    for s in range(full):
        if not reached[s]:
            continue
        if s == 0:
            best, arg = c[start, idx], np.full(m, -1)
        else:
            total = dp[s][:, None] + sub
            arg = np.argmin(total, axis=0)
            best = total[arg, cols]
        new = (cover & ~s) != 0
        v = cols[new]
        t = s | cover[v]
        better = best[v] < dp[t, v]
        v, t = v[better], t[better]
        dp[t, v] = best[v]
        parent[t, v] = s * (m + 1) + arg[v] + 1
        reached[t] = True
    j = int(np.argmin(dp[full]))
    if not np.isfinite(dp[full, j]):
        raise _infeasible(start, cand)
    rev, s = [], full
    while j >= 0:
        rev.append(cand[j])
        s, j = divmod(int(parent[s, j]), m + 1)
        j -= 1
    order = (start, *reversed(rev))
    return PathResult(order, path_cost(c, order), "covering-dp", True, time.perf_counter() - t0)


def brute_force_covering_path(
    cost: np.ndarray | Sequence[Sequence[float]], start: int, groups: Iterable[Iterable[int]]
) -> PathResult:
    """Reference covering path: every sequence of distinct candidate nodes (tests, benchmarks).

    Among the cheapest covering sequences the shortest, then the lexicographically first,
    is returned; any node outside the groups is never needed on a metric.
    """
    t0 = time.perf_counter()
    c, start, gs, cand = _check_groups(cost, start, groups)
    best: tuple[int, ...] | None = None
    best_cost = math.inf
    for r in range(len(cand) + 1):
        for seq in itertools.permutations(cand, r):
            order = (start, *seq)
            seen = set(order)
            if all(g & seen for g in gs):
                value = path_cost(c, order)
                if value < best_cost:
                    best, best_cost = order, value
    if best is None:
        raise _infeasible(start, cand)
    return PathResult(best, best_cost, "brute-force", True, time.perf_counter() - t0)


def arrangement_groups(
    instance: Instance, arrangement: Arrangement | Sequence[int]
) -> tuple[frozenset[int], ...]:
    """The node set of each object's true placement under ``arrangement``.

    Raises
    ------
    RoutingError
        If the arrangement does not give one valid placement index per object.
    """
    placement = arrangement.placement if isinstance(arrangement, Arrangement) else arrangement
    placement = tuple(placement)
    if len(placement) != instance.n_objects:
        raise RoutingError(
            f"arrangement has {len(placement)} placements, expected one per object "
            f"({instance.n_objects})"
        )
    out = []
    for obj, j in zip(instance.objects, placement, strict=True):
        if isinstance(j, bool) or not isinstance(j, (int, np.integer)):
            raise RoutingError(f"object {obj.name!r}: placement index {j!r} is not an integer")
        if not 0 <= j < len(obj.placements):
            raise RoutingError(
                f"object {obj.name!r}: placement index {j} is not in 0..{len(obj.placements) - 1}"
            )
        out.append(frozenset(obj.placements[j].nodes))
    return tuple(out)


def offline_optimal_path(
    instance: Instance, arrangement: Arrangement | Sequence[int], **kwargs: Any
) -> PathResult:
    """Shortest open path from the start that reveals every object of ``arrangement``.

    On ``instance.cost`` (the metric closure); keyword arguments go to :func:`covering_path`.
    """
    return covering_path(
        instance.cost, instance.start, arrangement_groups(instance, arrangement), **kwargs
    )


def offline_optimal_cost(
    instance: Instance, arrangement: Arrangement | Sequence[int], **kwargs: Any
) -> float:
    """Travel cost of :func:`offline_optimal_path` (the perfect-information hunt cost).

    Examples
    --------
    >>> from sh_opt import Instance
    >>> inst = Instance.from_matrix([[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"mug": {"1": .5, "2": .5}})
    >>> offline_optimal_cost(inst, (1,))  # the mug is at node 2
    2.0
    """
    return offline_optimal_path(instance, arrangement, **kwargs).cost
