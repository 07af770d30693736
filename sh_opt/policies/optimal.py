"""``optimal``: the closed-loop Bayes-optimal policy (computed by :func:`sh_opt.solve`).

The policy plays a :class:`sh_opt.exact.PolicyTable` (canonical belief state -> move), computed
once per instance in :meth:`OptimalPolicy.prepare`, taken from a solve
(:meth:`OptimalPolicy.from_table`, what :func:`sh_opt.solve` returns as ``result.policy``) or
read from a file (:meth:`OptimalPolicy.load`). A belief off the solved tree (the robot
deviated, or the ``walk`` movement passed through other nodes) is solved again from that
belief by the table, and the answer is kept. This module uses only the public API of
:mod:`sh_opt.exact` (``solve``, ``PolicyTable``); ``exact`` builds the policy only through
:meth:`OptimalPolicy.from_table`.

Optimality holds under both movement models: the ``walk`` optimum equals the ``direct`` one
(a direct robot can target every node it passes at no extra cost, and free observations never
hurt), and under ``walk`` this policy, re-planning at every node, attains it (checked against
the exact walk recursion :mod:`sh_opt.exact.walk` in ``tests/exact/test_walk_optimum.py``).

>>> import sh_opt
>>> inst = sh_opt.Instance.from_matrix(
...     [[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"mug": {"1": 0.5, "2": 0.5}})
>>> sh_opt.evaluate(inst, "optimal").expected_cost
1.5
"""

from __future__ import annotations

import os
from typing import TYPE_CHECKING, Any

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from .base import Policy, register

if TYPE_CHECKING:
    from ..exact.solve import PolicyTable, SearchConfig, SolveResult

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
    config : SearchConfig or None
        Search settings, as in :func:`sh_opt.solve` (default: the measured best).
    """

    name = "optimal"

    def __init__(self, time_limit: float | None = None, max_states: int | None = None,
                 config: SearchConfig | None = None) -> None:
        self.time_limit = time_limit
        self.max_states = max_states
        self.config = config
        self.table_: PolicyTable | None = None
        self.result_: SolveResult | None = None
        self.loaded_ = False  # a table given (from_table / load): it plays that instance only
        self.meta_: dict[str, Any] = {}

    @classmethod
    def from_table(cls, table: PolicyTable, *, time_limit: float | None = None,
                   max_states: int | None = None) -> OptimalPolicy:
        """A policy prepared for ``table.instance`` that plays ``table``."""
        policy = cls(time_limit=time_limit, max_states=max_states)
        policy.table_ = table
        policy.instance_ = table.instance
        policy.loaded_ = True
        return policy

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        table = self.table_
        if table is not None:
            if table.instance is instance:
                return
            from ..exact.solve import instance_checksum

            if instance_checksum(instance) == instance_checksum(table.instance):
                # the same content in another object: the same table, keyed to this object
                self.table_ = table.rebind(instance)
                self.instance_ = instance
                return
            if self.loaded_:
                raise PolicyError(
                    f"policy 'optimal' holds the table of {table.instance.name!r}; it cannot "
                    f"play {instance.name!r}, an instance with other content"
                )
            # a policy solved by an earlier prepare: solve the new instance
        from ..exact.solve import solve

        result = solve(instance, self.time_limit, max_states=self.max_states,
                       config=self.config)
        self.table_ = result.table
        self.instance_ = instance
        self.result_ = result

    def choose(self, belief: Belief) -> int:
        if self.table_ is None or belief.instance is not self.instance_:
            raise PolicyError("policy 'optimal' was not prepared for this instance")
        return self.table_.move(belief)

    def save(self, path: str | os.PathLike[str]) -> None:
        """Write the policy (its table, the instance and its checksum) to ``path``.

        Raises
        ------
        PolicyError
            If the policy is not prepared.
        """
        if self.table_ is None:
            raise PolicyError("policy 'optimal' is not prepared; nothing to save")
        meta = self.result_.to_dict() if self.result_ is not None else dict(self.meta_)
        self.table_.save(path, meta=meta)

    @classmethod
    def load(cls, path: str | os.PathLike[str],
             instance: Instance | None = None) -> OptimalPolicy:
        """Read a policy written by :meth:`save` (or ``sh-opt solve --save-policy``).

        Parameters
        ----------
        path : path-like
            The file.
        instance : Instance or None
            The instance to play it on: its content must be the saved one (checksum), else
            :class:`~sh_opt.errors.PolicyError`. Without, the instance stored in the file.
        """
        from ..exact.solve import PolicyTable

        table, meta = PolicyTable.load(path, instance)
        policy = cls.from_table(table, time_limit=table.time_limit,
                                max_states=table.max_states)
        policy.meta_ = meta
        return policy

    def info(self) -> dict[str, Any]:
        res = self.result_
        if res is None:
            keep = ("status", "expected_cost", "lower_bound")
            return {k: self.meta_[k] for k in keep if k in self.meta_}
        return {"status": res.status.value, "expected_cost": res.expected_cost,
                "lower_bound": res.lower_bound}
