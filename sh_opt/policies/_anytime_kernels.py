"""Compiled kernels of the anytime policies (numba; imported on first use only).

Orders are arrays of *positions* into a candidate list: ``e[i, j]`` is the closure cost from
candidate ``i`` to candidate ``j`` and ``first[i]`` the cost from the robot's node to
candidate ``i``. Every kernel is deterministic: fixed scan orders, ties to the lowest position,
improvements accepted only when they gain more than a relative ``1e-12``.

- :func:`held_karp_order` — exact shortest open path through all candidates (DP over subsets).
- :func:`local_order` — nearest neighbour, then 2-opt and or-opt moves until no move improves.
- :func:`open_loop_cost` — expected travel cost of following an order until every object is
  found (the objective of ``bayes-open-loop``), from the belief's live placements.
- :func:`improve_open_loop` — insertion moves on that objective until none improves.
- :func:`move_segment` — the or-opt move in place (shared with `_order_kernels`).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["held_karp_order", "local_order", "open_loop_cost", "improve_open_loop"]

_EPS = 1e-12


@numba.njit(cache=True)
def move_segment(order: np.ndarray, i: int, length: int, k: int,
                 tmp: np.ndarray) -> None:  # pragma: no cover
    """Or-opt move in place: take ``order[i:i+length]`` out and insert it before position ``k``
    of the rest (the order without the segment; ``k = len(rest)``: at the end). ``tmp`` is
    scratch of at least ``len(order)``."""
    m = len(order)
    seg = order[i:i + length].copy()
    r = 0
    for t in range(m):
        if t < i or t >= i + length:
            tmp[r] = order[t]
            r += 1
    w = 0
    for t in range(k):
        order[w] = tmp[t]
        w += 1
    for t in range(length):
        order[w] = seg[t]
        w += 1
    for t in range(k, m - length):
        order[w] = tmp[t]
        w += 1


@numba.njit(cache=True)
def held_karp_order(e: np.ndarray, first: np.ndarray) -> np.ndarray:  # pragma: no cover
    """Exact shortest open path from the robot through every candidate (positions).

    ``d[S, j]`` is the least cost of a path from the robot through the set ``S`` ending at
    ``j``, summed from the robot along the path, one arc at a time. Ties (exactly equal sums)
    go to the path whose last candidate has the lowest position, then the lowest
    second-to-last, and so on back to the robot: the end is the first position with the least
    ``d[full, j]`` and each predecessor the first ``i`` with ``d[S - j, i] + e[i, j] ==
    d[S, j]`` (that sum is the one the forward pass stored, so the match is exact). That is
    :func:`sh_opt.routing.held_karp_path`'s rule, so both return the same path, bit for bit
    (``tests/policies/test_tie_rules.py``).
    """
    m = len(first)
    out = np.empty(m, dtype=np.int64)
    if m == 0:
        return out
    full = (1 << m) - 1
    d = np.full((1 << m, m), np.inf)
    for j in range(m):
        d[1 << j, j] = first[j]
    for s in range(1, 1 << m):
        for i in range(m):
            v = d[s, i]
            if v == np.inf or not (s >> i) & 1:
                continue
            for j in range(m):
                if (s >> j) & 1:
                    continue
                t = s | (1 << j)
                w = v + e[i, j]
                if w < d[t, j]:
                    d[t, j] = w
    best = 0
    for j in range(1, m):
        if d[full, j] < d[full, best]:
            best = j
    s = full
    j = best
    for pos in range(m - 1, -1, -1):
        out[pos] = j
        prev = s ^ (1 << j)
        if prev == 0:
            break
        nxt = -1
        for i in range(m):
            if (prev >> i) & 1 and d[prev, i] + e[i, j] == d[s, j]:
                nxt = i
                break
        s = prev
        j = nxt
    return out


@numba.njit(cache=True)
def _path_len(order: np.ndarray, e: np.ndarray, first: np.ndarray) -> float:  # pragma: no cover
    total = first[order[0]]
    for t in range(1, len(order)):
        total += e[order[t - 1], order[t]]
    return total


@numba.njit(cache=True)
def _arc(e: np.ndarray, first: np.ndarray, x: int, y: int) -> float:  # pragma: no cover
    """Cost from ``x`` to ``y``; ``x = -1`` is the robot, ``y = -1`` the open end (free)."""
    if y < 0:
        return 0.0
    if x < 0:
        return first[y]
    return e[x, y]


@numba.njit(cache=True)
def local_order(e: np.ndarray, first: np.ndarray) -> np.ndarray:  # pragma: no cover
    """A short open path: nearest neighbour, then first-improvement 2-opt and or-opt.

    2-opt reverses a segment (asymmetric costs are handled: the reversed arcs are summed from
    prefix sums); or-opt moves a segment of 1-3 nodes elsewhere, unreversed. Each move's gain
    is computed in O(1). The loop stops when a whole scan finds no move gaining more than a
    relative 1e-12 (a fixed stopping rule, so the path is the same on every machine).
    """
    m = len(first)
    order = np.empty(m, dtype=np.int64)
    if m == 0:
        return order
    used = np.zeros(m, dtype=np.bool_)
    here = -1
    for t in range(m):
        best = -1
        bc = np.inf
        for j in range(m):
            if used[j]:
                continue
            c = first[j] if here < 0 else e[here, j]
            if c < bc:
                bc = c
                best = j
        order[t] = best
        used[best] = True
        here = best
    fwd = np.zeros(m)
    bwd = np.zeros(m)
    tmp = np.empty(m, dtype=np.int64)
    improved = True
    while improved:
        improved = False
        scale = _EPS * (1.0 + _path_len(order, e, first))
        for t in range(1, m):
            fwd[t] = fwd[t - 1] + e[order[t - 1], order[t]]
            bwd[t] = bwd[t - 1] + e[order[t], order[t - 1]]
        # 2-opt: reverse order[i..j]
        for i in range(m - 1):
            prev = order[i - 1] if i > 0 else -1
            for j in range(i + 1, m):
                nxt = order[j + 1] if j + 1 < m else -1
                old = (_arc(e, first, prev, order[i]) + fwd[j] - fwd[i]
                       + _arc(e, first, order[j], nxt))
                new = (_arc(e, first, prev, order[j]) + bwd[j] - bwd[i]
                       + _arc(e, first, order[i], nxt))
                if new < old - scale:
                    lo, hi = i, j
                    while lo < hi:
                        order[lo], order[hi] = order[hi], order[lo]
                        lo += 1
                        hi -= 1
                    improved = True
                    break
            if improved:
                break
        if improved:
            continue
        # or-opt: move order[i:i+L] between two consecutive nodes of the rest
        for L in range(1, 4):
            for i in range(m - L + 1):
                prev = order[i - 1] if i > 0 else -1
                nxt = order[i + L] if i + L < m else -1
                s0 = order[i]
                s1 = order[i + L - 1]
                gain_out = (_arc(e, first, prev, s0) + _arc(e, first, s1, nxt)
                            - _arc(e, first, prev, nxt))
                # insertion slots in the rest: between rest[k-1] and rest[k], k = 0..m-L
                n_rest = m - L
                for k in range(n_rest + 1):
                    if k == i:
                        continue
                    u = -1
                    if k > 0:
                        u = order[k - 1] if k - 1 < i else order[k - 1 + L]
                    v = -1
                    if k < n_rest:
                        v = order[k] if k < i else order[k + L]
                    add = (_arc(e, first, u, s0) + _arc(e, first, s1, v)
                           - _arc(e, first, u, v))
                    if add < gain_out - scale:
                        move_segment(order, i, L, k, tmp)
                        improved = True
                        break
                if improved:
                    break
            if improved:
                break
    return order


@numba.njit(cache=True)
def open_loop_cost(order: np.ndarray, e: np.ndarray, first: np.ndarray, inc_ptr: np.ndarray,
                   inc_pl: np.ndarray, pl_obj: np.ndarray, pl_prob: np.ndarray,
                   n_obj: int) -> float:  # pragma: no cover
    """Expected travel cost of visiting ``order`` until every unfound object is seen.

    ``sum_t e(n_{t-1}, n_t) Q_{t-1}``, ``Q_t`` the probability that some object is still
    unfound after the first ``t`` nodes (1 before the first move: the belief is not done).
    Live placements of candidate ``i`` are ``inc_pl[inc_ptr[i]:inc_ptr[i + 1]]``; each has an
    object column ``pl_obj`` and a posterior ``pl_prob``.
    """
    hit = np.zeros(len(pl_obj), dtype=np.bool_)
    f = np.zeros(n_obj)
    q = 1.0
    total = 0.0
    here = -1
    for t in range(len(order)):
        j = order[t]
        total += q * (first[j] if here < 0 else e[here, j])
        here = j
        for r in range(inc_ptr[j], inc_ptr[j + 1]):
            pl = inc_pl[r]
            if not hit[pl]:
                hit[pl] = True
                f[pl_obj[pl]] += pl_prob[pl]
        seen = 1.0
        for o in range(n_obj):
            seen *= min(max(f[o], 0.0), 1.0)
        q = min(max(1.0 - seen, 0.0), 1.0)
        if q <= 1e-15:
            break
    return total


@numba.njit(cache=True)
def _prefixes(order: np.ndarray, e: np.ndarray, first: np.ndarray, inc_ptr: np.ndarray,
              inc_pl: np.ndarray, pl_obj: np.ndarray, pl_prob: np.ndarray, pre_cost: np.ndarray,
              pre_f: np.ndarray, pre_q: np.ndarray,
              firstpos: np.ndarray) -> float:  # pragma: no cover
    """Fill the prefix states of ``order``; return its open-loop expected cost."""
    m = len(order)
    n_obj = pre_f.shape[1]
    firstpos[:] = m
    pre_cost[0] = 0.0
    pre_f[0, :] = 0.0
    pre_q[0] = 1.0
    here = -1
    for t in range(m):
        j = order[t]
        pre_cost[t + 1] = pre_cost[t] + pre_q[t] * _arc(e, first, here, j)
        here = j
        pre_f[t + 1, :] = pre_f[t, :]
        for r in range(inc_ptr[j], inc_ptr[j + 1]):
            pl = inc_pl[r]
            if firstpos[pl] == m:
                firstpos[pl] = t
                pre_f[t + 1, pl_obj[pl]] += pl_prob[pl]
        seen = 1.0
        for o in range(n_obj):
            seen *= min(max(pre_f[t + 1, o], 0.0), 1.0)
        pre_q[t + 1] = min(max(1.0 - seen, 0.0), 1.0)
    return pre_cost[m]


@numba.njit(cache=True)
def improve_open_loop(order: np.ndarray, e: np.ndarray, first: np.ndarray, inc_ptr: np.ndarray,
                      inc_pl: np.ndarray, pl_obj: np.ndarray, pl_prob: np.ndarray, n_obj: int,
                      max_passes: int) -> tuple:  # pragma: no cover
    """Insertion moves (one node to another place) on the open-loop expected cost.

    First improvement in a fixed scan order (after a move the scan goes on with the next
    node), at most ``max_passes`` scans. A candidate order
    is evaluated from the first position where it differs (the prefix states of the current
    order are kept) and abandoned as soon as its partial cost reaches the current cost (costs
    only grow). Returns the improved order and its expected cost.
    """
    m = len(order)
    order = order.copy()
    n_pl = len(pl_obj)
    pre_cost = np.zeros(m + 1)
    pre_f = np.zeros((m + 1, n_obj))
    pre_q = np.ones(m + 1)
    firstpos = np.empty(n_pl, dtype=np.int64)
    mark = np.zeros(n_pl, dtype=np.int64)
    cand = np.empty(m, dtype=np.int64)
    f = np.empty(n_obj)
    stamp = 0
    cur = _prefixes(order, e, first, inc_ptr, inc_pl, pl_obj, pl_prob, pre_cost, pre_f, pre_q,
                    firstpos)
    for _ in range(max_passes):
        improved = False
        scale = _EPS * (1.0 + abs(cur))
        for i in range(m):
            for k in range(m):
                if k == i:
                    continue
                lo = min(i, k)
                if i < k:
                    for t in range(i, k):
                        cand[t] = order[t + 1]
                    cand[k] = order[i]
                    for t in range(k + 1, m):
                        cand[t] = order[t]
                else:
                    cand[k] = order[i]
                    for t in range(k + 1, i + 1):
                        cand[t] = order[t - 1]
                    for t in range(i + 1, m):
                        cand[t] = order[t]
                stamp += 1
                cost = pre_cost[lo]
                f[:] = pre_f[lo, :]
                q = pre_q[lo]
                here = order[lo - 1] if lo > 0 else -1
                worse = False
                for t in range(lo, m):
                    j = cand[t]
                    cost += q * _arc(e, first, here, j)
                    if cost >= cur - scale:
                        worse = True
                        break
                    here = j
                    for r in range(inc_ptr[j], inc_ptr[j + 1]):
                        pl = inc_pl[r]
                        if firstpos[pl] >= lo and mark[pl] != stamp:
                            mark[pl] = stamp
                            f[pl_obj[pl]] += pl_prob[pl]
                    seen = 1.0
                    for o in range(n_obj):
                        seen *= min(max(f[o], 0.0), 1.0)
                    q = min(max(1.0 - seen, 0.0), 1.0)
                    if q <= 1e-15:
                        break
                if not worse:
                    for t in range(lo, m):
                        order[t] = cand[t]
                    cur = _prefixes(order, e, first, inc_ptr, inc_pl, pl_obj, pl_prob,
                                    pre_cost, pre_f, pre_q, firstpos)
                    improved = True
                    break
        if not improved:
            break
    return order, cur
