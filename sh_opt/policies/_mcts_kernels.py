"""Compiled kernel of ``mcts``'s ``plan`` leaf value (numba; imported on first use only).

:func:`plan_cost` is the open-loop expected travel cost of following a planned order of nodes
from the robot's node until every unfound object is seen, skipping every node that can no
longer show anything (all its live placements already passed earlier in the order), and the
order actually kept. It is the objective of
:func:`~sh_opt.policies._anytime_kernels.open_loop_cost` (the same value on an order without
such redundant nodes, checked by ``tests/policies/test_mcts_plan.py``), read directly from a
belief's placement posterior and a node-to-placement index built once per instance, so that a
new tree node costs one pass over its order (``O(len(order) * placements per node)``).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["plan_cost"]


@numba.njit(cache=True)
def plan_cost(order: np.ndarray, start: int, cost: np.ndarray, np_ptr: np.ndarray,
              np_pl: np.ndarray, pl_obj: np.ndarray, post: np.ndarray, unf: np.ndarray,
              n_obj: int, out: np.ndarray) -> tuple:  # pragma: no cover
    """Expected cost of following ``order`` open loop from ``start``; the kept order.

    Parameters
    ----------
    order
        Node indices, in the order to visit.
    start
        The robot's node.
    cost
        The instance's (closure) cost matrix.
    np_ptr, np_pl
        Placements containing node ``j``: ``np_pl[np_ptr[j]:np_ptr[j + 1]]``.
    pl_obj
        Object of every placement.
    post
        Posterior of every placement (0 for eliminated ones and for found objects).
    unf
        The unfound objects.
    n_obj
        Number of objects of the instance.
    out
        Receives the kept nodes (at least ``len(order)`` long).

    Returns
    -------
    (float, int)
        ``sum_t e(n_{t-1}, n_t) Q_{t-1}`` over the kept nodes (``Q_t`` the probability that
        some object is still unfound after the first ``t`` kept nodes, 1 before the first),
        and the number of kept nodes written to ``out`` (every useful node is kept, also
        after ``Q`` has reached 0 by rounding, so a kept order still covers every live
        placement).
    """
    n_pl = len(post)
    hit = np.zeros(n_pl, dtype=np.bool_)
    f = np.zeros(n_obj)
    n_zero = len(unf)  # unfound objects with no passed placement yet
    q = 1.0
    total = 0.0
    here = start
    kept = 0
    for t in range(len(order)):
        j = order[t]
        useful = False
        for r in range(np_ptr[j], np_ptr[j + 1]):
            pl = np_pl[r]
            if post[pl] > 0 and not hit[pl]:
                useful = True
                break
        if not useful:
            continue
        total += q * cost[here, j]
        here = j
        out[kept] = j
        kept += 1
        for r in range(np_ptr[j], np_ptr[j + 1]):
            pl = np_pl[r]
            if post[pl] > 0 and not hit[pl]:
                hit[pl] = True
                o = pl_obj[pl]
                if f[o] == 0.0:
                    n_zero -= 1
                f[o] += post[pl]
        if n_zero == 0:
            seen = 1.0
            for i in range(len(unf)):
                seen *= min(max(f[unf[i]], 0.0), 1.0)
            q = min(max(1.0 - seen, 0.0), 1.0)
    return total, kept

