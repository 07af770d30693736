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

__all__ = ["plan_cost", "repair_cost"]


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


@numba.njit(cache=True)
def repair_cost(order: np.ndarray, start: int, cost: np.ndarray, np_ptr: np.ndarray,
                np_pl: np.ndarray, pl_obj: np.ndarray, post: np.ndarray, unf: np.ndarray,
                n_obj: int, horizon: int, out: np.ndarray) -> tuple:  # pragma: no cover
    """:func:`plan_cost` of the best of ``order`` and its front moves; the kept order.

    The front moves change the order's first arc only: for ``j`` in ``1 .. horizon``,
    reversing the prefix ``order[0..j]`` (a 2-opt move with the robot's node) and moving
    ``order[j]`` to the front (an insertion move). They repair an order inherited by a node
    the robot reached off the order's first node, whose order otherwise starts by going back
    to that first node. Ties keep the earlier candidate (``order`` itself first).

    Returns
    -------
    (float, int)
        The least :func:`plan_cost` and the length of its kept order, written to ``out``.
    """
    n = len(order)
    tmp = np.empty(n, dtype=np.int64)
    buf = np.empty(n, dtype=np.int64)
    best, kept = plan_cost(order, start, cost, np_ptr, np_pl, pl_obj, post, unf, n_obj, out)
    top = min(horizon, n - 1)
    for move in range(2):
        for j in range(1, top + 1):
            if move == 0:  # reverse order[0..j]
                for i in range(j + 1):
                    tmp[i] = order[j - i]
            else:  # order[j] first, then order without it
                tmp[0] = order[j]
                for i in range(j):
                    tmp[i + 1] = order[i]
            for i in range(j + 1, n):
                tmp[i] = order[i]
            c, k = plan_cost(tmp, start, cost, np_ptr, np_pl, pl_obj, post, unf, n_obj, buf)
            if c < best - 1e-12 * max(1.0, abs(best)):
                best = c
                kept = k
                for i in range(k):
                    out[i] = buf[i]
    return best, kept
