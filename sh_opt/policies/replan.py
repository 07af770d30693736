"""``salesman-replan``: the salesman's shortest open path, re-planned at every decision.

At a belief with robot node :math:`n_t` and candidate set :math:`C_t` (the nodes that can
still show an unfound object, ``belief.candidates``) the policy computes

.. math:: \\pi^*_t = \\arg\\min_{\\pi \\in \\mathrm{Perm}(C_t)} \\; e_{n_t \\pi_1}
          + \\sum_{i \\ge 1} e_{\\pi_i \\pi_{i+1}}

and goes to :math:`\\pi^*_{t,1}`. Unlike the paper's ``salesman`` (one path from the start,
followed strictly), the path drops nodes whose posterior became zero and is re-planned from
where the robot is. The decision is a function of ``(node, C_t)``, so it is memoised on that
pair (beliefs with different visited sets but the same candidates share it).

Path solvers (the choice is written down in ``formulations/anytime.md``):

``|C_t| <= exact_max_nodes``
    exact Held–Karp (compiled, :func:`~sh_opt.policies._anytime_kernels.held_karp_order`).
    Its tie rule is ``salesman``'s: among paths with exactly equal sums (summed from the robot
    along the path, as the programme forms them; orders equal on paper whose sums round
    differently are not tied) it keeps the one whose last candidate has the lowest node index,
    then the lowest second-to-last, and so on back to the robot; so it returns
    :func:`sh_opt.routing.held_karp_path`'s path, bit for bit
    (``tests/policies/test_tie_rules.py``: brute force on integer grids, and the two
    programmes on 300 Euclidean grids). Decision: the backward pass once took the first
    predecessor within a relative 1e-12 of the optimum, so on sums equal on paper but
    rounded apart it could follow another path than ``salesman`` (25 of 4,250 Euclidean
    4 x 4 grids); it now matches exactly, so one rule, stated once, holds for both
    (no exact expected cost on instances/paper and instances/generated moved);
beyond, ``beyond="local"`` (default)
    nearest neighbour improved by 2-opt and or-opt until no move gains (compiled, a fixed
    stopping rule: the same path on every machine, milliseconds at 90 nodes);
beyond, ``beyond="or-tools"``
    :func:`sh_opt.routing.open_path` with OR-Tools under a solution limit (reproducible as
    long as the time limit is not hit; 0.1-1 s per decision).
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from ..routing import HELD_KARP_LIMIT, RoutingError, open_path
from .base import Policy, register


def same_instance(a: Instance, b: Instance | None) -> bool:
    """Whether a belief's instance is the one a policy was prepared for (equal counts)."""
    return a is b or (b is not None and a == b)

__all__ = ["SalesmanReplan", "BEYOND"]

BEYOND = ("local", "or-tools")

#: Default Held–Karp limit: about 1 ms per plan at 12 nodes, 30 ms at 16 (compiled).
EXACT_MAX_NODES = 12


@register
class SalesmanReplan(Policy):
    """Go to the first node of the shortest open path through the remaining candidates.

    Parameters
    ----------
    exact_max_nodes
        Largest candidate set planned exactly by Held–Karp (at most
        :data:`sh_opt.routing.HELD_KARP_LIMIT`).
    beyond
        Path solver for larger sets: ``"local"`` (compiled 2-opt + or-opt) or
        ``"or-tools"`` (:func:`sh_opt.routing.open_path`).
    solution_limit, time_limit_s
        OR-Tools settings for ``beyond="or-tools"`` (the solution limit makes it reproducible).

    Examples
    --------
    >>> from sh_opt import Instance, policies
    >>> from sh_opt.belief import Belief
    >>> inst = Instance.from_matrix([[0, 1, 3], [1, 0, 2], [3, 2, 0]],
    ...                             {"mug": {"1": 0.5, "2": 0.5}})
    >>> pol = policies.get("salesman-replan"); pol.prepare(inst)
    >>> b = Belief.prior(inst).observe_mask(0, 0)
    >>> pol.plan(b)   # 0 -> 1 -> 2 costs 3, 0 -> 2 -> 1 costs 5
    (1, 2)
    """

    name = "salesman-replan"

    def __init__(self, exact_max_nodes: int = EXACT_MAX_NODES, beyond: str = "local",
                 solution_limit: int = 100, time_limit_s: float = 10.0) -> None:
        if not 0 <= exact_max_nodes <= HELD_KARP_LIMIT:
            raise ValueError(f"exact_max_nodes={exact_max_nodes!r} not understood; expected "
                             f"0..{HELD_KARP_LIMIT}")
        if beyond not in BEYOND:
            raise ValueError(f"beyond={beyond!r} not understood; expected one of "
                             f"{', '.join(BEYOND)}")
        if not solution_limit >= 1:
            raise ValueError(f"solution_limit={solution_limit!r} not understood; expected >= 1")
        if not time_limit_s > 0:
            raise ValueError(f"time_limit_s={time_limit_s!r} not understood; expected > 0")
        self.exact_max_nodes = exact_max_nodes
        self.beyond = beyond
        self.solution_limit = solution_limit
        self.time_limit_s = time_limit_s

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        self.plans_: dict[tuple[int, bytes], tuple[int, ...]] = {}
        self.counts_ = {"held-karp": 0, "local": 0, "or-tools": 0}

    def plan(self, belief: Belief) -> tuple[int, ...]:
        """The re-planned path from the robot's node through the candidates (nodes, in order).

        Raises
        ------
        PolicyError
            If the policy is not prepared, the belief is of another instance, or no finite
            path exists.
        """
        inst = self.instance_
        if inst is None:
            raise PolicyError(f"policy {self.name!r} is not prepared; call prepare first")
        if not same_instance(belief.instance, inst):
            raise PolicyError(f"policy {self.name!r} was prepared for {inst.name!r}, not for "
                              f"{belief.instance.name!r}")
        cand = belief.candidates
        key = (belief.node, cand.tobytes())
        hit = self.plans_.get(key)
        if hit is None:
            hit = self.plans_[key] = self._solve(belief.node, cand)
        return hit

    def _solve(self, node: int, cand: np.ndarray) -> tuple[int, ...]:
        if len(cand) == 0:
            raise PolicyError("no node is worth visiting, but the hunt is not over")
        from . import _anytime_kernels as kern

        cost = self.instance_.cost
        e = np.ascontiguousarray(cost[np.ix_(cand, cand)])
        first = np.ascontiguousarray(cost[node, cand])
        if not (np.all(np.isfinite(first)) and np.all(np.isfinite(e))):
            raise PolicyError(f"policy {self.name!r}: some candidate cannot be reached from "
                              f"node {self.instance_.nodes[node]!r} or from another candidate")
        if len(cand) <= self.exact_max_nodes:
            self.counts_["held-karp"] += 1
            pos = kern.held_karp_order(e, first)
        elif self.beyond == "local":
            self.counts_["local"] += 1
            pos = kern.local_order(e, first)
        else:
            self.counts_["or-tools"] += 1
            try:
                path = open_path(cost, node, [int(n) for n in cand], method="or-tools",
                                 time_limit_s=self.time_limit_s,
                                 solution_limit=self.solution_limit)
            except RoutingError as err:
                raise PolicyError(f"policy {self.name!r}: {err}") from err
            return tuple(int(n) for n in path.visits)
        return tuple(int(cand[i]) for i in pos)

    def choose(self, belief: Belief) -> int:
        return self.plan(belief)[0]

    def info(self) -> dict[str, Any]:
        counts = getattr(self, "counts_", None)
        if counts is None:
            return {}
        return {"method": "re-planned open path", "plans": dict(counts),
                "exact_max_nodes": self.exact_max_nodes, "beyond": self.beyond}
