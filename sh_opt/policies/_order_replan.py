"""The closed-loop cost of a *re-planning* order policy on sampled arrangements (compiled).

The policy (the base of ``mcts(root_replan=K)``, :mod:`~sh_opt.policies._mcts_replan`): hold
an order of the candidates; at each step go to its first node that can still show an unfound
object; after the look, drop every node that can show nothing any more and, when anything
besides the visited node was dropped (a find made other nodes useless), re-optimise the rest as
an open path from the robot's node (:func:`~sh_opt.policies._order_kernels.improve_path`,
2-opt and or-opt, at most ``max_moves`` moves); stop when everything is found. Unlike
:func:`~sh_opt.policies._order_kernels.skip_cost` (the order followed as it is, skipping) the
rest of the route adapts to what was found.

A node is *useful* when one of its placements has positive posterior, belongs to an unfound
object, and contains no node looked at since the start of the rollout (a look that did not see
the object there eliminates the placement): the belief's ``candidates`` along the sampled hunt,
without Bayes' rule (only which placements are still possible matters, not their
probabilities). ``tests/policies/test_order_replan.py`` checks the kernel against hunts replayed
with ``Belief.observe_mask``.
"""

from __future__ import annotations

import numba
import numpy as np

from ._order_kernels import improve_path

__all__ = ["replan_cost"]


@numba.njit(cache=True, inline="always")
def _useful(j: int, np_ptr: np.ndarray, np_pl: np.ndarray, post: np.ndarray,
            elim: np.ndarray, found: np.ndarray, col: np.ndarray,
            pl_obj: np.ndarray) -> bool:  # pragma: no cover
    """Node ``j`` can still show an unfound object: one of its placements has positive
    posterior, is not eliminated, and belongs to an object not yet found."""
    for r in range(np_ptr[j], np_ptr[j + 1]):
        pl = np_pl[r]
        if post[pl] > 0 and not elim[pl] and not found[col[pl_obj[pl]]]:
            return True
    return False


@numba.njit(cache=True)
def replan_cost(order: np.ndarray, start: int, cost: np.ndarray, np_ptr: np.ndarray,
                np_pl: np.ndarray, pl_ptr: np.ndarray, pl_node: np.ndarray, post: np.ndarray,
                col: np.ndarray, pl_obj: np.ndarray, truepl: np.ndarray,
                max_moves: int) -> float:  # pragma: no cover
    """Mean cost, over the sampled arrangements ``truepl``, of the re-planning order policy of
    the module docstring started with ``order`` (node indices, every candidate once; its
    first node is the first move when useful). Arguments as
    :func:`~sh_opt.policies._order_kernels.skip_cost`; ``max_moves`` caps each re-optimisation
    (0: none, the order is only followed and skipped)."""
    m = len(order)
    n_s, n_c = truepl.shape
    n_pl = len(pl_obj)
    total = 0.0
    cur = np.empty(m, dtype=np.int64)
    found = np.zeros(n_c, dtype=np.bool_)
    elim = np.zeros(n_pl, dtype=np.bool_)
    for s in range(n_s):
        found[:] = False
        elim[:] = False
        n_left = n_c
        for t in range(m):
            cur[t] = order[t]
        n = m
        here = start
        while n_left > 0 and n > 0:
            # first useful node of the current order
            pick = -1
            for t in range(n):
                if _useful(cur[t], np_ptr, np_pl, post, elim, found, col, pl_obj):
                    pick = t
                    break
            if pick < 0:
                break
            j = cur[pick]
            total += cost[here, j]
            here = j
            # the look at j: objects whose true placement contains j are found; every other
            # placement containing j is eliminated
            for r in range(np_ptr[j], np_ptr[j + 1]):
                pl = np_pl[r]
                c = col[pl_obj[pl]]
                if c < 0 or found[c]:
                    continue
                tp = truepl[s, c]
                at = False
                for q in range(pl_ptr[tp], pl_ptr[tp + 1]):
                    if pl_node[q] == j:
                        at = True
                        break
                if at:
                    found[c] = True
                    n_left -= 1
                else:
                    elim[pl] = True
            if n_left == 0:
                break
            # drop the visited node and every node that can show nothing any more
            w = 0
            dropped = 0
            for t in range(n):
                k = cur[t]
                if t == pick:
                    continue
                if _useful(k, np_ptr, np_pl, post, elim, found, col, pl_obj):
                    cur[w] = k
                    w += 1
                elif t > pick:
                    dropped += 1
            n = w
            if dropped > 0 and max_moves > 0 and n > 1:
                better = improve_path(cur[:n].copy(), here, cost, max_moves)[0]
                for t in range(n):
                    cur[t] = better[t]
    return total / n_s
