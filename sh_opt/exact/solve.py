"""The closed-loop Bayes-optimal policy: ``sh_opt.solve``.

The optimal expected remaining cost of a state (robot at ``c``, visited set ``V``, found set
``F``) satisfies

.. math::

    V^*(c, V, F) = \\min_{m \\in C(V, F)} \\Big[ e_{c m}
        + \\sum_{S} P(S \\mid m) \\, V^*(m, V \\cup \\{m\\}, F \\cup S) \\Big],
    \\qquad V^*(\\cdot, \\cdot, \\text{all}) = 0,

where ``C`` are the nodes with positive posterior probability of showing an unfound object and
``S`` runs over the sets of objects that may be seen at ``m``. :func:`solve` computes it by a
memoised, budgeted depth-first branch-and-bound (:mod:`sh_opt.exact._kernel`, compiled with
numba) with the admissible bounds of :mod:`sh_opt.exact.bounds`, and returns the policy with
certified bounds. The optimum is the same under the ``direct`` and ``walk`` movement models
(see ``formulations/optimal.md``, "Walk movement").
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass
from enum import StrEnum
from typing import TYPE_CHECKING

import numpy as np

from ..hunt import check_movement
from ..instance import Instance
from ._problem import Problem, _kernel, _Table

if TYPE_CHECKING:
    from ..policies.optimal import OptimalPolicy


__all__ = ["solve", "SolveResult", "SolveStatus"]

#: Relative tolerance of the consistency checks between bounds and values.
_RTOL = 1e-9
_FIRST_CHUNK = 1 << 14
#: With a limit, each run asks "is the optimum below lower + _BISECT * (upper - lower)?"
_BISECT = 0.25
#: Default limit on the memo table (bytes).
MAX_MEMORY_BYTES = 2 << 30


class SolveStatus(StrEnum):
    """How good a :class:`SolveResult` is."""

    OPTIMAL = "optimal"
    TIME_LIMIT = "time-limit"
    STATE_LIMIT = "state-limit"
    MEMORY_LIMIT = "memory-limit"


@dataclass(frozen=True)
class SolveResult:
    """The Bayes-optimal policy of an instance, or the best policy found within the limits.

    Attributes
    ----------
    policy : OptimalPolicy
        The returned policy (registry name ``"optimal"``), ready to drive hunts or sessions.
    value : float
        Exact expected travel cost of ``policy`` (the upper bound).
    lower_bound : float
        Certified lower bound on the optimal expected cost (equal to ``value`` if optimal).
    status : SolveStatus
        ``OPTIMAL``, or the limit that stopped the search.
    states_expanded : int
        Search-state expansions (re-expansions after a budget stop included).
    states_stored : int
        Entries of the memo table at the end.
    peak_memory_bytes : int
        Largest total size of the solver's arrays (memo and policy tables, scratch, data).
    runtime_s : float
        Wall time.
    incumbent : float
        Exact value of the one-step look-ahead policy used as the initial upper bound.
    """

    policy: OptimalPolicy
    value: float
    lower_bound: float
    status: SolveStatus
    states_expanded: int
    states_stored: int
    peak_memory_bytes: int
    runtime_s: float
    incumbent: float

    def __post_init__(self) -> None:
        if self.runtime_s < 0:
            raise ValueError(f"runtime_s = {self.runtime_s} < 0 not understood.")
        if not (math.isfinite(self.value) and math.isfinite(self.lower_bound)):
            raise ValueError(
                f"value {self.value} and lower bound {self.lower_bound} must be finite"
            )
        if self.lower_bound > self.value * (1 + _RTOL) + 1e-12:
            raise ValueError(f"lower bound {self.lower_bound} exceeds the value {self.value}")
        if self.status is SolveStatus.OPTIMAL and self.gap > 1e-7:
            raise ValueError(f"status optimal with a gap of {self.gap}")
        if self.states_expanded < 0 or self.states_stored < 0 or self.peak_memory_bytes < 0:
            raise ValueError("counts must be non-negative")

    @property
    def gap(self) -> float:
        """Relative optimality gap ``(value - lower_bound) / value`` (0 if the value is 0)."""
        return 0.0 if self.value <= 0 else max(0.0, (self.value - self.lower_bound) / self.value)

    def summary(self) -> str:
        """One line: status, value, bound, gap, states, run time."""
        return (
            f"{self.status.value}: value {self.value:.6g}, lower bound {self.lower_bound:.6g}, "
            f"gap {100 * self.gap:.3g}%, {self.states_expanded} states expanded, "
            f"{self.runtime_s:.3g} s"
        )


def _policy_value(
    prob: Problem, memo: _Table, root: tuple[int, int, int, bool], bounds: _Table | None = None
) -> tuple[float, _Table]:
    """Exact value and table of the hybrid policy: the memo's optimal moves, else the
    look-ahead on the child bounds of ``bounds`` (default: the memo's)."""
    K = _kernel()
    bounds = memo if bounds is None else bounds
    ev = _Table()
    frozen = np.zeros(K.N_COUNTERS, dtype=np.int64)  # no room: the memo gets no new entries
    while True:
        cur, visited, found, observe = root
        value = K.policy_value(cur, visited, found, 0 if observe else 1, observe, prob.pb,
                               memo.arrays, bounds.arrays, ev.arrays, prob.sc, ev.ctr, frozen)
        if not ev.ctr[K.C_FULL]:
            return float(value), ev
        ev.grow()


def solve(
    instance: Instance,
    time_limit: float | None = None,
    *,
    max_states: int | None = None,
    max_memory_bytes: int | None = MAX_MEMORY_BYTES,
    movement: str = "direct",
) -> SolveResult:
    """The Bayes-optimal policy of an instance, with certified bounds.

    Parameters
    ----------
    instance : Instance
        The instance.
    time_limit : float or None
        Wall-time limit in seconds (``None``: none). On reaching it, the best policy found is
        returned with status ``TIME_LIMIT``.
    max_states : int or None
        Limit on the state expansions (machine-independent; status ``STATE_LIMIT``).
    max_memory_bytes : int or None
        The memo table is not grown beyond this size (status ``MEMORY_LIMIT``).
    movement : str
        ``"direct"`` or ``"walk"``: the optimum is the same under both.

    Returns
    -------
    SolveResult
        ``value`` is the exact expected cost of ``policy``; ``lower_bound`` is certified.

    Raises
    ------
    ValueError
        For a negative or NaN limit or an unknown movement.

    Examples
    --------
    >>> import sh_opt
    >>> inst = sh_opt.Instance.from_matrix(
    ...     [[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"mug": {"1": 0.5, "2": 0.5}})
    >>> res = sh_opt.solve(inst)
    >>> res.status.value, res.value
    ('optimal', 1.5)
    """
    # the walk optimum equals the direct one (a direct robot can target every node it passes
    # at no extra cost; free observations never hurt), and the re-planning policy attains it
    # under walk: checked against the exact walk recursion in tests/test_walk_optimum.py
    check_movement(movement)
    for name, lim in (("time_limit", time_limit), ("max_states", max_states),
                      ("max_memory_bytes", max_memory_bytes)):
        if lim is not None and not lim >= 0:  # (NaN too)
            raise ValueError(f"{name} = {lim} not understood; expected a number >= 0.")
    t0 = time.perf_counter()
    prob = Problem(instance)
    result = _solve(prob, (prob.local[instance.start], 0, 0, True), time_limit, max_states, t0,
                    max_memory_bytes)
    from ..policies.optimal import OptimalPolicy

    policy = OptimalPolicy(time_limit=time_limit, max_states=max_states)
    policy._adopt(instance, prob, result["actions"])
    res = SolveResult(policy=policy, runtime_s=time.perf_counter() - t0,
                      **{k: v for k, v in result.items() if k != "actions"})
    policy.result_ = res
    return res


def _solve(
    prob: Problem, root: tuple, time_limit, max_states, t0: float,
    max_memory_bytes: int | None = MAX_MEMORY_BYTES,
) -> dict:
    """The search loop: budgeted runs from the root until settled or out of budget."""
    K = _kernel()
    memo = _Table()
    t_eval = time.perf_counter()
    incumbent, greedy = _policy_value(prob, memo, root)
    # keep time for the final evaluation of the returned policy (a few times the incumbent's)
    reserve = 3 * (time.perf_counter() - t_eval)
    deadline = None if time_limit is None else max(0.0, time_limit - reserve)
    peak = prob.nbytes + memo.nbytes + greedy.nbytes
    beta = incumbent * (1 + 1e-9) + 1e-12  # the optimum lies below: the search settles it
    target, bisect = beta, time_limit is not None or max_states is not None
    lower, status, chunk, rate = 0.0, None, _FIRST_CHUNK, None
    cur, visited, found, observe = root
    while status is None:
        ctr = memo.ctr
        allowed = chunk
        if max_states is not None:
            allowed = min(allowed, max_states - int(ctr[K.C_EXPANDED]))
        if deadline is not None:
            left = deadline - (time.perf_counter() - t0)
            if left <= 0:
                allowed = 0
            elif rate:  # (rate * left is infinite under an infinite time limit)
                allowed = min(allowed, int(min(rate * left, allowed)) + 1)
        ctr[K.C_MAX_EXPAND] = ctr[K.C_EXPANDED] + max(allowed, 0)
        ctr[K.C_ABORT] = 0
        t1, e1 = time.perf_counter(), int(ctr[K.C_EXPANDED])
        value, exact = K.search(cur, visited, found, target, 0 if observe else 1, observe,
                                prob.pb, memo.arrays, prob.sc, ctr)
        peak = max(peak, prob.nbytes + memo.nbytes + greedy.nbytes)
        if ctr[K.C_FULL]:
            if max_memory_bytes is None or 3 * memo.nbytes <= max_memory_bytes:
                memo.grow()  # (old and new table coexist while growing)
                continue
            lower = max(lower, value)  # stopped by the full table: still a lower bound
            status = SolveStatus.MEMORY_LIMIT
            break
        rate = (int(ctr[K.C_EXPANDED]) - e1) / max(time.perf_counter() - t1, 1e-6)
        if exact:  # the optimum (it is below the target)
            lower, status = value, SolveStatus.OPTIMAL
            break
        lower = max(lower, value)  # a fail-high (>= target) or, if stopped, a weaker bound
        if lower >= incumbent * (1 - 1e-9):  # the incumbent is proven optimal
            status = SolveStatus.OPTIMAL
        elif ctr[K.C_ABORT]:
            chunk *= 2
            if max_states is not None and ctr[K.C_EXPANDED] >= max_states:
                status = SolveStatus.STATE_LIMIT
            elif deadline is not None and time.perf_counter() - t0 >= deadline:
                status = SolveStatus.TIME_LIMIT
        if bisect:  # anytime bounds: settle "optimum < target?" half-way up the gap
            target = lower + _BISECT * (beta - lower)
    value, table = _policy_value(prob, memo, root)
    peak = max(peak, prob.nbytes + memo.nbytes + greedy.nbytes + table.nbytes)
    candidates = [(value, table), (incumbent, greedy)]
    if status is not SolveStatus.OPTIMAL:
        # the memo's optimal moves, else the incumbent's own rule: never worse than it
        candidates.append(_policy_value(prob, memo, root, bounds=_Table()))
    peak = max(peak, prob.nbytes + memo.nbytes + sum(t.nbytes for _, t in candidates))
    value, table = min(candidates, key=lambda c: c[0])
    if lower > value * (1 + _RTOL) + 1e-12 or (
        status is SolveStatus.OPTIMAL and abs(value - lower) > 1e-7 * max(1.0, value)
    ):
        raise RuntimeError(f"solver inconsistency: policy value {value}, lower bound {lower}")
    if status is SolveStatus.OPTIMAL:
        lower = value
    return dict(
        value=value,
        lower_bound=min(lower, value),
        status=status,
        states_expanded=int(memo.ctr[K.C_EXPANDED]),
        states_stored=int(memo.ctr[K.C_ENTRIES]),
        peak_memory_bytes=int(peak),
        incumbent=incumbent,
        actions=table.actions(),
    )
