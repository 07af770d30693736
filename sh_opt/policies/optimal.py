"""``optimal``: the closed-loop Bayes-optimal policy (computed by :func:`sh_opt.solve`).

The policy is a table from canonical belief states to moves, computed once per instance in
:meth:`OptimalPolicy.prepare` (or adopted from a :class:`~sh_opt.exact.solve.SolveResult`). A
belief off the solved tree (the robot deviated, or the ``walk`` movement passed through other
nodes) is solved again from that belief, and the answer is kept.

Optimality holds under both movement models: the ``walk`` optimum equals the ``direct`` one
(a direct robot can target every node it passes at no extra cost, and free observations never
hurt), and under ``walk`` this policy, re-planning at every node, attains it (checked against
the exact walk recursion :mod:`sh_opt.exact.walk` in ``tests/test_walk_optimum.py``).

>>> import sh_opt
>>> inst = sh_opt.Instance.from_matrix(
...     [[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"mug": {"1": 0.5, "2": 0.5}})
>>> sh_opt.evaluate(inst, "optimal").expected_cost
1.5
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from .base import Policy, register

__all__ = ["OptimalPolicy"]


@register
class OptimalPolicy(Policy):
    """The Bayes-optimal policy: minimises the expected travel cost over all policies.

    .. math::

        V^*(c, V, F) = \\min_m \\Big[ e_{c m} + \\sum_S P(S \\mid m)\\,
            V^*(m, V \\cup \\{m\\}, F \\cup S) \\Big]

    Parameters
    ----------
    time_limit : float or None
        Passed to :func:`sh_opt.solve` (per solve); past it the policy is the best one found.
    max_states : int or None
        Expansion limit per solve, as in :func:`sh_opt.solve`.
    """

    name = "optimal"

    def __init__(self, time_limit: float | None = None, max_states: int | None = None) -> None:
        self.time_limit = time_limit
        self.max_states = max_states

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        if getattr(self, "result_", None) is not None and self.instance_ is instance:
            return
        from ..exact.solve import solve

        result = solve(instance, self.time_limit, max_states=self.max_states)
        self.tables_ = result.policy.tables_
        self.instance_ = instance
        self.result_ = result

    def _adopt(self, instance: Instance, problem: Any, actions: dict[int, int]) -> None:
        """Take the policy table computed by the solver (used by :func:`sh_opt.solve`)."""
        self.instance_ = instance
        self.result_ = None
        self.tables_ = {None: (problem, actions)}

    def choose(self, belief: Belief) -> int:
        inst = self.instance_
        if inst is None or belief.instance is not inst:
            raise PolicyError("policy 'optimal' was not prepared for this instance")
        if belief.done:
            raise PolicyError("policy 'optimal' asked for a move after every object was found")
        problem, actions = self._table_for(belief.node)
        cur, visited, found = problem.state(belief.node, belief.visited, belief.found)
        key = problem.key(cur, visited, found)
        if key not in actions:
            from ..exact.solve import _solve

            res = _solve(problem, (cur, visited, found, False), self.time_limit,
                         self.max_states, time.perf_counter())
            # the moves already in the table stay: the reported value is the exact value
            # of the policy they define (a limited re-solve may choose otherwise there)
            actions.update({k: m for k, m in res["actions"].items() if k not in actions})
        return int(problem.nodes[actions[key]])

    def _table_for(self, node: int) -> tuple[Any, dict[int, int]]:
        problem, actions = self.tables_[None]
        if node in problem.local:
            return problem, actions
        if node not in self.tables_:
            from ..exact._problem import Problem

            self.tables_[node] = (Problem(self.instance_, extra=node), {})
        return self.tables_[node]

    def info(self) -> dict[str, Any]:
        res = getattr(self, "result_", None)
        if res is None:
            return {}
        return {"status": res.status.value, "value": res.value, "lower_bound": res.lower_bound}
