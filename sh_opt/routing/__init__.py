"""Path solvers under the bounding policies: open shortest paths and covering paths.

- :func:`open_path` — shortest open path from a start through a node set: exact Held–Karp
  (:func:`held_karp_path`) where fast, OR-Tools (:func:`ortools_path`) beyond.
- :func:`covering_path` — shortest open path that visits at least one node of every group
  (exact DP); :func:`offline_optimal_path` / :func:`offline_optimal_cost` apply it to a fixed
  arrangement of an instance (the perfect-information bound).

Every solver returns a :class:`PathResult` saying its method and whether it is optimal.
"""

from .covering import (
    COVERING_MAX_STATES,
    CoveringTooLargeError,
    arrangement_groups,
    brute_force_covering_path,
    covering_fallback,
    covering_path,
    covering_solvers,
    covering_states,
    offline_optimal_cost,
    offline_optimal_path,
    register_covering_solver,
)
from .ortools_path import ortools_path
from .path import (
    EXACT_MAX_NODES,
    HELD_KARP_LIMIT,
    PathResult,
    RoutingError,
    brute_force_path,
    held_karp_path,
    open_path,
    path_cost,
)

__all__ = [
    "COVERING_MAX_STATES",
    "CoveringTooLargeError",
    "EXACT_MAX_NODES",
    "HELD_KARP_LIMIT",
    "PathResult",
    "RoutingError",
    "arrangement_groups",
    "brute_force_covering_path",
    "brute_force_path",
    "covering_path",
    "covering_fallback",
    "covering_solvers",
    "covering_states",
    "held_karp_path",
    "offline_optimal_cost",
    "offline_optimal_path",
    "open_path",
    "ortools_path",
    "path_cost",
    "register_covering_solver",
]
