"""The paper's two bounding policies (Section IV; Algorithms 'Salesman Search' and 'Offline
Optimal Search' of the appendix).

``salesman``
    One shortest open path from the start through every node with positive prior, computed
    once in :meth:`Salesman.prepare` on the metric closure :math:`e` and followed strictly in
    path order until all objects are found:

    .. math:: \\pi^* = \\arg\\min_{\\pi} \\; e_{n_0,\\pi_1} + \\sum_{i \\ge 1}
              e_{\\pi_i, \\pi_{i+1}}, \\qquad n_{t+1} = \\text{first } \\pi_i
              \\text{ not visited yet.}

    As in the paper it disregards the distribution: it does **not** skip a path node whose
    posterior has become zero (the path is "calculated once and not reevaluated"). Exact
    (Held–Karp) up to ``exact_max_nodes`` support nodes, OR-Tools beyond; :meth:`info` says
    which, whether the tour is optimal, and its cost.
``offline-optimal``
    Told the arrangement :math:`X` (clairvoyant), it follows the shortest open path from the
    start that reveals every object (:func:`sh_opt.routing.offline_optimal_path`, exact): the
    perfect-information lower bound on any policy's cost.

Under the ``walk`` movement both re-decide at every node passed; a path node already seen on
the way is skipped, which never costs more (triangle inequality of the closure).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from ..routing import (
    COVERING_MAX_STATES,
    EXACT_MAX_NODES,
    HELD_KARP_LIMIT,
    PathResult,
    RoutingError,
    covering_fallback,
    covering_solvers,
    covering_states,
    offline_optimal_path,
    open_path,
)
from .base import Policy, register

__all__ = ["Salesman", "OfflineOptimal"]


def _follow(path: PathResult, belief: Belief, name: str) -> int:
    """The first node of ``path`` (after its start) that ``belief`` has not visited."""
    visited = belief.visited
    for node in path.visits:
        if not visited >> node & 1:
            return node
    raise PolicyError(
        f"policy {name!r}: every node of its path is visited but objects remain unfound"
    )


@register
class Salesman(Policy):
    """Follow one precomputed shortest open path through all nodes with positive prior.

    Parameters
    ----------
    exact_max_nodes
        Largest number of support nodes (start excluded) solved exactly by Held–Karp; larger
        ones go to OR-Tools. At most :data:`sh_opt.routing.HELD_KARP_LIMIT`.
    time_limit_s
        OR-Tools time limit in seconds: a safety cap. It is rarely reached with the default
        ``solution_limit``; where it is, the tour depends on the machine's speed.
    solution_limit
        OR-Tools solution limit (default 300), so that the tour, and every result built on
        it, is the same on every machine. Measured here: 0.1 s at 20 nodes, 0.5 s at 50,
        1.6 s at 100, 9 s at 250 for 200 solutions. ``None`` leaves only the time limit.

    Examples
    --------
    >>> from sh_opt import Instance, policies
    >>> inst = Instance.from_matrix([[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"mug": {"1": .5, "2": .5}})
    >>> pol = policies.get("salesman")
    >>> pol.prepare(inst)
    >>> pol.info()["tour"], pol.info()["method"], pol.info()["optimal"]
    (['0', '1', '2'], 'held-karp', True)
    """

    name = "salesman"

    def __init__(
        self,
        exact_max_nodes: int = EXACT_MAX_NODES,
        time_limit_s: float = 60.0,
        solution_limit: int | None = 300,
    ):
        if not 0 <= exact_max_nodes <= HELD_KARP_LIMIT:
            raise ValueError(
                f"exact_max_nodes={exact_max_nodes!r} not understood; expected 0.."
                f"{HELD_KARP_LIMIT}"
            )
        if not time_limit_s > 0:
            raise ValueError(f"time_limit_s={time_limit_s!r} not understood; expected > 0")
        if solution_limit is not None and not solution_limit >= 1:
            raise ValueError(f"solution_limit={solution_limit!r} not understood; expected >= 1")
        self.exact_max_nodes = exact_max_nodes
        self.time_limit_s = time_limit_s
        self.solution_limit = solution_limit

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        nodes = sorted(instance.support - {instance.start})
        try:
            self.path_ = open_path(
                instance.cost,
                instance.start,
                nodes,
                exact_max_nodes=self.exact_max_nodes,
                time_limit_s=self.time_limit_s,
                solution_limit=self.solution_limit,
            )
        except RoutingError as err:
            raise PolicyError(f"policy 'salesman' on {instance.name!r}: {err}") from err

    def choose(self, belief: Belief) -> int:
        return _follow(self._path(), belief, self.name)

    def _path(self) -> PathResult:
        path = getattr(self, "path_", None)
        if path is None:
            raise PolicyError("policy 'salesman' is not prepared; call prepare(instance) first")
        return path

    def info(self) -> dict[str, Any]:
        path = getattr(self, "path_", None)
        if path is None:
            return {}
        return {
            "method": path.method,
            "optimal": path.optimal,
            "tour_cost": path.cost,
            "tour": [self.instance_.nodes[n] for n in path.order],
            "solve_time_s": path.runtime_s,
        }


@register
class OfflineOptimal(Policy):
    """Clairvoyant bound: the shortest open path that reveals every object of the arrangement.

    Parameters
    ----------
    method
        Covering solver: ``"auto"`` (exact DP, or a registered exact fallback such as the TPP
        MILP where the DP is too big), ``"dp"``, or a registered solver name.
    max_states
        Largest covering-DP table (see :func:`sh_opt.routing.covering_path`).
    """

    name = "offline-optimal"
    clairvoyant = True

    def __init__(self, method: str = "auto", max_states: int = COVERING_MAX_STATES):
        if method not in covering_solvers():
            raise ValueError(
                f"method={method!r} not understood; expected one of {', '.join(covering_solvers())}"
            )
        self.method = method
        self.max_states = max_states

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        self.paths_: dict[tuple[int, ...], PathResult] = {}
        self.current_: tuple[int, ...] | None = None
        # worst case over arrangements: every object unseen at the start, candidates = the
        # largest possible union of true placements
        widest = sum(max(len(p.nodes) for p in o.placements) for o in instance.objects)
        cand = min(widest, len(instance.support - {instance.start}))
        states = covering_states(instance.n_objects, cand)
        dp_only = self.method == "dp" or (self.method == "auto" and not covering_fallback())
        if dp_only and states > self.max_states:
            raise PolicyError(
                f"policy 'offline-optimal' on {instance.name!r}: the covering DP may need "
                f"2^{instance.n_objects} x {cand} = {states} states, above max_states="
                f"{self.max_states}, and no fallback covering solver is registered"
            )

    def reveal(self, arrangement: tuple[int, ...]) -> None:
        self.path(arrangement)
        self.current_ = tuple(int(j) for j in arrangement)

    def path(self, arrangement: tuple[int, ...]) -> PathResult:
        """The covering path for ``arrangement`` (computed on first use, then memoised).

        Raises
        ------
        PolicyError
            If the policy is not prepared, or the arrangement is invalid or too big.
        """
        if self.instance_ is None:
            raise PolicyError("policy 'offline-optimal' is not prepared; call prepare first")
        key = tuple(int(j) for j in arrangement)
        if key not in self.paths_:
            try:
                self.paths_[key] = offline_optimal_path(
                    self.instance_, key, method=self.method, max_states=self.max_states
                )
            except RoutingError as err:
                raise PolicyError(f"policy 'offline-optimal': {err}") from err
        return self.paths_[key]

    def choose(self, belief: Belief) -> int:
        if self.current_ is None:
            raise PolicyError("policy 'offline-optimal' needs reveal(arrangement) before choose")
        return _follow(self.paths_[self.current_], belief, self.name)

    def info(self) -> dict[str, Any]:
        paths = list(getattr(self, "paths_", {}).values())
        if not paths:
            return {}
        return {
            "method": "+".join(sorted({p.method for p in paths})),
            "optimal": all(p.optimal for p in paths),
            "arrangements_solved": len(paths),
            "mean_path_cost": float(np.mean([p.cost for p in paths])),
        }
