"""Compiled order local search on the open-loop expected cost (numba; imported on first use).

:func:`improve_order` improves an order of candidate positions (the arrays of
:class:`~sh_opt.policies._lookahead.BeliefView`) by 2-opt (reverse a stretch) and or-opt
(move a stretch of 1-3 nodes elsewhere, either way round, also to the very end: a node of little
mass "dropped" until the rest is done) on the objective of
:func:`~sh_opt.policies._anytime_kernels.open_loop_cost`,

.. math:: C(\\pi) = \\sum_{t \\ge 1} e(\\pi_{t-1}, \\pi_t) \\, Q_{t-1},
          \\qquad Q_t = 1 - \\prod_{k \\text{ unfound}} F_k(t),

``F_k(t)`` the posterior mass of object ``k``'s live placements among the first ``t`` nodes.
This is the probabilistic TSP's classical improvement (an a-priori tour scored by its
expected cost, here the open-loop cost of a purchaser who stops when done).

Cost of one move. A move changes positions ``lo..hi`` only; the visited *set* after ``hi`` is the
same as in the current order, so ``Q`` after ``hi`` is unchanged and the candidate's cost is

    ``prefix cost to lo + (arcs lo..hi, re-scored) + Q_{hi+1} e(π'_hi, π_{hi+1}) + suffix``

with the prefix and suffix read from arrays of the current order: ``O((hi - lo) x placements
per node)``, not ``O(m x objects)`` as a full re-evaluation. ``prod F_k`` is carried as the
number of objects with ``F_k = 0`` and the sum of ``log F_k`` over the rest (so one placement
costs one logarithm, whatever the number of objects). The partial cost is abandoned as soon as
it reaches the incumbent's (costs only grow). First improvement in a fixed scan order, moves
accepted only when they gain more than a relative ``1e-9``, at most ``max_scans`` scans: the
result is a function of the input arrays only (deterministic on every machine).
"""

from __future__ import annotations

import math

import numba
import numpy as np

from ._anytime_kernels import move_segment

__all__ = ["improve_order", "order_cost", "draw_placements", "skip_cost", "improve_skip",
           "path_length", "improve_path", "kick_path", "ruin_recreate_skip",
           "kick_skip"]

_REL = 1e-9


@numba.njit(cache=True)
def _arc(e: np.ndarray, first: np.ndarray, x: int, y: int) -> float:  # pragma: no cover
    return first[y] if x < 0 else e[x, y]


@numba.njit(cache=True)
def _q(nz: int, lp: float) -> float:  # pragma: no cover
    if nz > 0:
        return 1.0
    return min(max(-math.expm1(lp), 0.0), 1.0)


@numba.njit(cache=True)
def _prefixes(order, e, first, inc_ptr, inc_pl, pl_obj, pl_prob, n_obj, pre_cost, pre_q,
              pre_nz, pre_lp, pre_f, firstpos) -> float:  # pragma: no cover
    """Prefix states of ``order`` (cost, Q, zero count, log-sum, F per object, first position
    of each placement); returns the order's cost."""
    m = len(order)
    firstpos[:] = m
    f = np.zeros(n_obj)
    nz = n_obj
    lp = 0.0
    pre_cost[0] = 0.0
    pre_q[0] = 1.0
    pre_nz[0] = nz
    pre_lp[0] = 0.0
    pre_f[0, :] = 0.0
    here = -1
    for t in range(m):
        j = order[t]
        pre_cost[t + 1] = pre_cost[t] + pre_q[t] * _arc(e, first, here, j)
        here = j
        for r in range(inc_ptr[j], inc_ptr[j + 1]):
            pl = inc_pl[r]
            if firstpos[pl] == m:
                firstpos[pl] = t
                o = pl_obj[pl]
                old = f[o]
                new = old + pl_prob[pl]
                f[o] = new
                if old <= 0.0:
                    if new > 0.0:
                        nz -= 1
                        lp += math.log(min(new, 1.0))
                else:
                    lp += math.log(min(new, 1.0)) - math.log(min(old, 1.0))
        pre_f[t + 1, :] = f
        pre_nz[t + 1] = nz
        pre_lp[t + 1] = lp
        pre_q[t + 1] = _q(nz, lp)
    return pre_cost[m]


@numba.njit(cache=True)
def order_cost(order: np.ndarray, e: np.ndarray, first: np.ndarray, inc_ptr: np.ndarray,
               inc_pl: np.ndarray, pl_obj: np.ndarray, pl_prob: np.ndarray,
               n_obj: int) -> float:  # pragma: no cover
    """The open-loop expected cost of ``order`` as :func:`improve_order` computes it."""
    m = len(order)
    return _prefixes(order, e, first, inc_ptr, inc_pl, pl_obj, pl_prob, n_obj,
                     np.zeros(m + 1), np.ones(m + 1), np.zeros(m + 1, dtype=np.int64),
                     np.zeros(m + 1), np.zeros((m + 1, n_obj)),
                     np.empty(len(pl_obj), dtype=np.int64))


@numba.njit(cache=True)
def _eval(seg, lo, hi, order, bound, e, first, inc_ptr, inc_pl, pl_obj, pl_prob, pre_cost,
          pre_q, pre_nz, pre_lp, pre_f, firstpos, mark, fst, fwork,
          stamp) -> float:  # pragma: no cover
    """Cost of the order equal to ``order`` except ``seg`` at positions ``lo..hi``; ``inf``
    once the partial cost reaches ``bound``."""
    m = len(order)
    cost = pre_cost[lo]
    q = pre_q[lo]
    nz = pre_nz[lo]
    lp = pre_lp[lo]
    here = order[lo - 1] if lo > 0 else -1
    if hi + 1 < m:  # the suffix after hi+1 is the current order's: abandon against it too
        bound -= pre_cost[m] - pre_cost[hi + 2]
    for t in range(hi - lo + 1):
        j = seg[t]
        cost += q * _arc(e, first, here, j)
        if cost >= bound:
            return np.inf
        here = j
        for r in range(inc_ptr[j], inc_ptr[j + 1]):
            pl = inc_pl[r]
            if firstpos[pl] >= lo and mark[pl] != stamp:
                mark[pl] = stamp
                o = pl_obj[pl]
                if fst[o] != stamp:
                    fst[o] = stamp
                    fwork[o] = pre_f[lo, o]
                old = fwork[o]
                new = old + pl_prob[pl]
                fwork[o] = new
                if old <= 0.0:
                    if new > 0.0:
                        nz -= 1
                        lp += math.log(min(new, 1.0))
                else:
                    lp += math.log(min(new, 1.0)) - math.log(min(old, 1.0))
        q = _q(nz, lp)
    if hi + 1 < m:
        cost += pre_q[hi + 1] * e[here, order[hi + 1]]
        if cost >= bound:
            return np.inf
        cost += pre_cost[m] - pre_cost[hi + 2]
    return cost


@numba.njit(cache=True)
def _or_seg(order: np.ndarray, i: int, s: int, j: int, rev: int,
            seg: np.ndarray) -> tuple:  # pragma: no cover
    """Or-opt: ``order[i..i+s-1]`` (reversed if ``rev``) moved after position ``j``
    (``-1``: to the front); the changed positions ``(lo, hi)``, their nodes in ``seg``."""
    w = 0
    if j > i + s - 1:  # forward: order[i+s..j], then the stretch
        for t in range(i + s, j + 1):
            seg[w] = order[t]
            w += 1
        for t in range(s):
            seg[w] = order[i + s - 1 - t] if rev else order[i + t]
            w += 1
        return i, j
    for t in range(s):  # backward: the stretch, then order[j+1..i-1]
        seg[w] = order[i + s - 1 - t] if rev else order[i + t]
        w += 1
    for t in range(j + 1, i):
        seg[w] = order[t]
        w += 1
    return j + 1, i + s - 1


@numba.njit(cache=True)
def _neighbours(e: np.ndarray, first: np.ndarray, k: int) -> tuple:  # pragma: no cover
    """The ``k`` nearest other candidates of every candidate, and of the robot (row ``m``)."""
    m = len(first)
    k = min(k, m - 1) if m > 1 else 0
    nn = np.empty((m + 1, max(k, 1)), dtype=np.int64)
    for a in range(m):
        idx = np.argsort(e[a], kind="mergesort")
        w = 0
        for b in idx:
            if b != a and w < k:
                nn[a, w] = b
                w += 1
    idx = np.argsort(first, kind="mergesort")
    for w in range(k):
        nn[m, w] = idx[w]
    return nn, k


@numba.njit(cache=True)
def improve_order(order: np.ndarray, e: np.ndarray, first: np.ndarray, inc_ptr: np.ndarray,
                  inc_pl: np.ndarray, pl_obj: np.ndarray, pl_prob: np.ndarray, n_obj: int,
                  max_scans: int, n_neighbours: int = 0) -> tuple:  # pragma: no cover
    """2-opt and or-opt (stretches of 1-3, both orientations) on the open-loop expected cost.

    Parameters
    ----------
    order
        Candidate positions, a permutation of ``0..m-1`` (not modified).
    e, first, inc_ptr, inc_pl, pl_obj, pl_prob, n_obj
        The arrays of :meth:`~sh_opt.policies._lookahead.BeliefView.arrays`.
    max_scans
        At most this many scans over all moves (a scan without an accepted move ends it).
    n_neighbours
        0: every move. ``k > 0``: neighbour lists (the classical TSP pruning): 2-opt moves
        whose new first arc goes to one of the ``k`` nearest candidates, or-opt moves that
        put a stretch just before or after one of the ``k`` nearest candidates of either of
        its ends (about ``14 k m`` moves per scan instead of ``6.5 m^2``), plus every
        stretch to the front and to the end.

    Returns
    -------
    (numpy.ndarray, float, int, int)
        The improved order, its open-loop expected cost, the moves accepted and the scans run.
    """
    m = len(order)
    order = order.copy()
    n_pl = len(pl_obj)
    pre_cost = np.zeros(m + 1)
    pre_q = np.ones(m + 1)
    pre_nz = np.zeros(m + 1, dtype=np.int64)
    pre_lp = np.zeros(m + 1)
    pre_f = np.zeros((m + 1, n_obj))
    firstpos = np.empty(n_pl, dtype=np.int64)
    mark = np.zeros(n_pl, dtype=np.int64)
    fst = np.zeros(n_obj, dtype=np.int64)
    fwork = np.zeros(n_obj)
    seg = np.empty(m, dtype=np.int64)
    pos = np.empty(m, dtype=np.int64)
    stamp = 0
    moves = 0
    scans = 0
    cur = _prefixes(order, e, first, inc_ptr, inc_pl, pl_obj, pl_prob, n_obj, pre_cost, pre_q,
                    pre_nz, pre_lp, pre_f, firstpos)
    if m < 2:
        return order, cur, 0, 0
    nn, k_nn = _neighbours(e, first, n_neighbours if n_neighbours > 0 else 0)
    full = n_neighbours <= 0
    width = m if full else k_nn
    for t in range(m):
        pos[order[t]] = t
    while scans < max_scans:
        scans += 1
        improved = False
        # 2-opt: reverse order[i..k]
        for i in range(m - 1):
            for w in range(width):
                if full:
                    k = w
                else:  # new arc (order[i-1], order[k]): order[k] a neighbour of order[i-1]
                    k = pos[nn[order[i - 1] if i > 0 else m, w]]
                if k <= i:
                    continue
                for t in range(k - i + 1):
                    seg[t] = order[k - t]
                stamp += 1
                bound = cur - _REL * (1.0 + abs(cur))
                c = _eval(seg, i, k, order, bound, e, first, inc_ptr, inc_pl, pl_obj,
                          pl_prob, pre_cost, pre_q, pre_nz, pre_lp, pre_f, firstpos, mark,
                          fst, fwork, stamp)
                if c < bound:
                    for t in range(k - i + 1):
                        order[i + t] = seg[t]
                        pos[seg[t]] = i + t
                    cur = _prefixes(order, e, first, inc_ptr, inc_pl, pl_obj, pl_prob, n_obj,
                                    pre_cost, pre_q, pre_nz, pre_lp, pre_f, firstpos)
                    moves += 1
                    improved = True
        # or-opt: order[i..i+s-1] (or reversed) moved after position j (j = -1: the front)
        n_try = m + 1 if full else 4 * k_nn + 2
        for s in range(1, 4):
            for i in range(m - s + 1):
                for x in range(n_try):
                    for rev in range(2):
                        if rev == 1 and s == 1:
                            continue
                        if full:
                            j = x - 1
                        elif x >= 4 * k_nn:  # the front and the end
                            j = -1 if x == 4 * k_nn else m - 1
                        else:  # next to a neighbour c of either end: after c or before c
                            end = order[i] if x < 2 * k_nn else order[i + s - 1]
                            j = pos[nn[end, (x // 2) % k_nn]] - (x % 2)
                        if i - 1 <= j <= i + s - 1 or j < -1 or j >= m:
                            continue
                        lo, hi = _or_seg(order, i, s, j, rev, seg)
                        stamp += 1
                        bound = cur - _REL * (1.0 + abs(cur))
                        c = _eval(seg, lo, hi, order, bound, e, first, inc_ptr, inc_pl,
                                  pl_obj, pl_prob, pre_cost, pre_q, pre_nz, pre_lp, pre_f,
                                  firstpos, mark, fst, fwork, stamp)
                        if c < bound:
                            for t in range(hi - lo + 1):
                                order[lo + t] = seg[t]
                                pos[seg[t]] = lo + t
                            cur = _prefixes(order, e, first, inc_ptr, inc_pl, pl_obj, pl_prob,
                                            n_obj, pre_cost, pre_q, pre_nz, pre_lp, pre_f,
                                            firstpos)
                            moves += 1
                            improved = True
        if not improved:
            break
    return order, cur, moves, scans


@numba.njit(cache=True)
def draw_placements(post: np.ndarray, obj_first: np.ndarray, unf: np.ndarray,
                    u: np.ndarray) -> np.ndarray:  # pragma: no cover
    """Arrangements of the unfound objects drawn from a belief by inverse CDF.

    Row ``s``, column ``c``: the placement (global index) of object ``unf[c]`` where the
    cumulative posterior over its placements (``obj_first[k]:obj_first[k + 1]``) first exceeds
    ``u[s, unf[c]]`` times its total; never a placement of posterior 0. The same uniforms give
    coupled arrangements for every belief of a decision (common random numbers).
    """
    n_s = u.shape[0]
    out = np.empty((n_s, len(unf)), dtype=np.int64)
    for c in range(len(unf)):
        k = unf[c]
        lo, hi = obj_first[k], obj_first[k + 1]
        tot = 0.0
        last = lo
        for pl in range(lo, hi):
            if post[pl] > 0:
                tot += post[pl]
                last = pl
        for s in range(n_s):
            x = u[s, k] * tot
            pick = last
            acc = 0.0
            for pl in range(lo, hi):
                if post[pl] > 0:
                    acc += post[pl]
                    if acc > x:
                        pick = pl
                        break
            out[s, c] = pick
    return out


@numba.njit(cache=True)
def skip_cost(order: np.ndarray, start: int, cost: np.ndarray, np_ptr: np.ndarray,
              np_pl: np.ndarray, pl_ptr: np.ndarray, pl_node: np.ndarray, post: np.ndarray,
              col: np.ndarray, pl_obj: np.ndarray, truepl: np.ndarray) -> float:  # pragma: no cover
    """Mean cost, over sampled arrangements, of following ``order`` and skipping every node
    that can show no unfound object when it is reached: the closed-loop cost of an a-priori
    order (the probabilistic TSP's objective, for a purchaser who stops when done).

    Parameters
    ----------
    order
        Node indices (every candidate once).
    start
        The robot's node.
    cost
        The instance's closure costs.
    np_ptr, np_pl
        Placements containing node ``j``: ``np_pl[np_ptr[j]:np_ptr[j + 1]]``.
    pl_ptr, pl_node
        Nodes of placement ``pl``: ``pl_node[pl_ptr[pl]:pl_ptr[pl + 1]]``.
    post
        The belief's placement posterior (0: eliminated, or the object found).
    col
        Column of every object in ``truepl`` (``-1``: found).
    pl_obj
        Object of every placement.
    truepl
        ``truepl[s, c]``: the placement of the ``c``-th unfound object in sample ``s``
        (:func:`draw_placements`).
    """
    m = len(order)
    n_s, n_c = truepl.shape
    n_nodes = len(np_ptr) - 1
    pos = np.full(n_nodes, m, dtype=np.int64)
    for t in range(m):
        pos[order[t]] = t
    fpos = np.empty(n_c, dtype=np.int64)
    total = 0.0
    for s in range(n_s):
        for c in range(n_c):
            pl = truepl[s, c]
            best = m
            for r in range(pl_ptr[pl], pl_ptr[pl + 1]):
                best = min(best, pos[pl_node[r]])
            fpos[c] = best
        here = start
        for t in range(m):
            j = order[t]
            for r in range(np_ptr[j], np_ptr[j + 1]):
                pl = np_pl[r]
                if post[pl] > 0 and fpos[col[pl_obj[pl]]] >= t:
                    total += cost[here, j]
                    here = j
                    break
    return total / n_s


@numba.njit(cache=True)
def improve_skip(order: np.ndarray, start: int, cost: np.ndarray, np_ptr: np.ndarray,
                 np_pl: np.ndarray, pl_ptr: np.ndarray, pl_node: np.ndarray, post: np.ndarray,
                 col: np.ndarray, pl_obj: np.ndarray, truepl: np.ndarray, max_scans: int,
                 n_neighbours: int, horizon: int) -> tuple:  # pragma: no cover
    """Insertion and 2-opt moves with neighbour lists on :func:`skip_cost`.

    Moves: one node put just before or after one of its ``n_neighbours`` nearest nodes of
    the order, or at the end (dropped until the rest is done); a stretch reversed so that a
    node is followed by one of its nearest. Only moves that change a position below
    ``horizon`` (``<= 0``: anywhere) are tried. First improvement, a move accepted when it
    gains more than a relative ``1e-9``, at most ``max_scans`` scans; every move is scored
    in full on the same sampled arrangements (common random numbers), so the result is a
    function of the inputs. Returns ``(order, cost, moves, scans)``.
    """
    m = len(order)
    order = order.copy()
    cand = np.empty(m, dtype=np.int64)
    cur = skip_cost(order, start, cost, np_ptr, np_pl, pl_ptr, pl_node, post, col, pl_obj,
                    truepl)
    if m < 3:
        return order, cur, 0, 0
    k_nn = min(n_neighbours, m - 1)
    nn = np.empty((m, max(k_nn, 1)), dtype=np.int64)  # positions in the *initial* order
    sub = np.empty(m)
    init = order.copy()
    for a in range(m):
        for b in range(m):
            sub[b] = cost[init[a], init[b]]
        sub[a] = np.inf
        idx = np.argsort(sub, kind="mergesort")
        for w in range(k_nn):
            nn[a, w] = init[idx[w]]
    slot = np.full(len(np_ptr) - 1, -1, dtype=np.int64)
    for a in range(m):
        slot[init[a]] = a
    pos = np.full(len(np_ptr) - 1, -1, dtype=np.int64)
    hor = m if horizon <= 0 else horizon
    moves = 0
    scans = 0
    while scans < max_scans:
        scans += 1
        improved = False
        for a in range(m):
            node = init[a]
            for w in range(k_nn + 1):
                for side in range(2):
                    for t in range(m):
                        pos[order[t]] = t
                    i = pos[node]
                    if w == k_nn:
                        if side == 1:
                            continue
                        k = m - 1
                    else:
                        k = pos[nn[a, w]] + side
                        if k > i:
                            k -= 1
                    if k == i or min(i, k) >= hor:
                        continue
                    w2 = 0
                    for t in range(m):  # remove i, insert at k
                        if t == i:
                            continue
                        if w2 == k:
                            cand[w2] = node
                            w2 += 1
                        cand[w2] = order[t]
                        w2 += 1
                    if w2 == k:
                        cand[w2] = node
                    c = skip_cost(cand, start, cost, np_ptr, np_pl, pl_ptr, pl_node, post,
                                  col, pl_obj, truepl)
                    if c < cur - 1e-9 * (1.0 + abs(cur)):
                        cur = c
                        order[:] = cand
                        moves += 1
                        improved = True
        for i in range(1, min(m - 1, hor)):
            for w in range(k_nn):
                for t in range(m):
                    pos[order[t]] = t
                k = pos[nn[slot[order[i - 1]], w]]
                if k <= i:
                    continue
                cand[:] = order
                for t in range(k - i + 1):
                    cand[i + t] = order[k - t]
                c = skip_cost(cand, start, cost, np_ptr, np_pl, pl_ptr, pl_node, post, col,
                              pl_obj, truepl)
                if c < cur - 1e-9 * (1.0 + abs(cur)):
                    cur = c
                    order[:] = cand
                    moves += 1
                    improved = True
        if not improved:
            break
    return order, cur, moves, scans


@numba.njit(cache=True)
def path_length(order: np.ndarray, start: int, cost: np.ndarray) -> float:  # pragma: no cover
    """Length of the open path ``start -> order[0] -> ... -> order[-1]``."""
    total = 0.0
    here = start
    for t in range(len(order)):
        total += cost[here, order[t]]
        here = order[t]
    return total


@numba.njit(cache=True)
def improve_path(order: np.ndarray, start: int, cost: np.ndarray,
                 max_moves: int) -> tuple:  # pragma: no cover
    """``order`` (node indices) improved on the length of its open path from ``start``.

    The moves of :func:`~sh_opt.policies._anytime_kernels.local_order` (2-opt: reverse a
    stretch, asymmetric costs summed from prefix sums; or-opt: move a stretch of 1-3 nodes
    elsewhere, unreversed), first improvement, restarted after every accepted move, at most
    ``max_moves`` moves; a move is accepted when it gains more than a relative ``1e-12`` (a
    fixed rule: the result is a function of the inputs). The path's end is free. Returns
    ``(order, length, moves)``.
    """
    m = len(order)
    order = order.copy()
    fwd = np.zeros(m)
    bwd = np.zeros(m)
    tmp = np.empty(m, dtype=np.int64)
    moves = 0
    improved = m > 1
    while improved and moves < max_moves:
        improved = False
        length = path_length(order, start, cost)
        scale = 1e-12 * (1.0 + length)
        for t in range(1, m):
            fwd[t] = fwd[t - 1] + cost[order[t - 1], order[t]]
            bwd[t] = bwd[t - 1] + cost[order[t], order[t - 1]]
        for i in range(m - 1):  # 2-opt: reverse order[i..j]
            prev = start if i == 0 else order[i - 1]
            for j in range(i + 1, m):
                old = cost[prev, order[i]] + fwd[j] - fwd[i]
                new = cost[prev, order[j]] + bwd[j] - bwd[i]
                if j + 1 < m:
                    old += cost[order[j], order[j + 1]]
                    new += cost[order[i], order[j + 1]]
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
            moves += 1
            continue
        for L in range(1, 4):  # or-opt: move order[i:i+L] between two nodes of the rest
            for i in range(m - L + 1):
                prev = start if i == 0 else order[i - 1]
                s0 = order[i]
                s1 = order[i + L - 1]
                out = cost[prev, s0]
                if i + L < m:
                    out += cost[s1, order[i + L]] - cost[prev, order[i + L]]
                n_rest = m - L
                for k in range(n_rest + 1):
                    if k == i:
                        continue
                    u = start
                    if k > 0:
                        u = order[k - 1] if k - 1 < i else order[k - 1 + L]
                    add = cost[u, s0]
                    if k < n_rest:
                        v = order[k] if k < i else order[k + L]
                        add += cost[s1, v] - cost[u, v]
                    if add < out - scale:
                        move_segment(order, i, L, k, tmp)
                        improved = True
                        break
                if improved:
                    break
            if improved:
                break
        if improved:
            moves += 1
    return order, path_length(order, start, cost), moves


@numba.njit(cache=True)
def _double_bridge(order: np.ndarray, cut: np.ndarray, out: np.ndarray) -> bool:  # pragma: no cover
    """Write the double-bridge move of ``order`` at the three cut points ``cut`` (taken modulo
    its length and sorted: ``A = [0, i)``, ``B = [i, j)``, ``C = [j, k)``, ``D = [k, m)``
    becomes ``A C B D``) into ``out``; return False (``out`` untouched) when two cuts coincide
    and the move is the identity."""
    m = len(order)
    a = cut[0] % m
    b = cut[1] % m
    c = cut[2] % m
    i = min(a, b, c)
    k = max(a, b, c)
    j = a + b + c - i - k
    if i == j or j == k:
        return False
    w = 0
    for t in range(i):
        out[w] = order[t]
        w += 1
    for t in range(j, k):
        out[w] = order[t]
        w += 1
    for t in range(i, j):
        out[w] = order[t]
        w += 1
    for t in range(k, m):
        out[w] = order[t]
        w += 1
    return True


@numba.njit(cache=True)
def kick_path(order: np.ndarray, start: int, cost: np.ndarray, cuts: np.ndarray,
              max_moves: int) -> tuple:  # pragma: no cover
    """Iterated local search on the open path's length: :func:`improve_path`, then for each
    row ``(i, j, k)`` of ``cuts`` a double-bridge kick of the incumbent (``A B C D`` with
    ``B = [i, j)``, ``C = [j, k)`` becomes ``A C B D``; the cut points are taken modulo the
    order's length and sorted) followed by :func:`improve_path`, kept when strictly shorter
    (relative ``1e-12``). The cuts come from the caller (a seeded generator), so the result is
    a function of the inputs. Returns ``(order, length, accepted kicks)``.
    """
    m = len(order)
    best, best_len, _ = improve_path(order, start, cost, max_moves)
    accepted = 0
    if m < 4:
        return best, best_len, accepted
    cand = np.empty(m, dtype=np.int64)
    for r in range(cuts.shape[0]):
        if not _double_bridge(best, cuts[r], cand):
            continue
        out, length, _ = improve_path(cand, start, cost, max_moves)
        if length < best_len - 1e-12 * (1.0 + best_len):
            best = out
            best_len = length
            accepted += 1
    return best, best_len, accepted


@numba.njit(cache=True)
def ruin_recreate_skip(order: np.ndarray, start: int, cost: np.ndarray, np_ptr: np.ndarray,
                       np_pl: np.ndarray, pl_ptr: np.ndarray, pl_node: np.ndarray,
                       post: np.ndarray, col: np.ndarray, pl_obj: np.ndarray,
                       truepl: np.ndarray, ruins: np.ndarray) -> tuple:  # pragma: no cover
    """Ruin-and-recreate on :func:`skip_cost` (large moves for the closed-loop order).

    For each row ``(kind, centre, size)`` of ``ruins`` (``centre`` modulo the order's length,
    ``size`` at least 2 and at most the length): remove from the incumbent either the stretch
    of ``size`` positions starting at ``centre`` (``kind`` even) or the node at ``centre`` and
    its ``size - 1`` nearest nodes of the order (``kind`` odd, a "related" set); put the removed
    nodes back one by one (in their incumbent order) at the position of least added path length
    (the end of the order included); keep the result when its skip cost on the same sampled
    arrangements is lower by more than a relative ``1e-9``. The rows come from the caller (a
    seeded generator), so the result is a function of the inputs. Returns
    ``(order, skip cost, accepted rows)``.
    """
    m = len(order)
    best = order.copy()
    best_c = skip_cost(best, start, cost, np_ptr, np_pl, pl_ptr, pl_node, post, col, pl_obj,
                       truepl)
    accepted = 0
    if m < 3:
        return best, best_c, accepted
    removed = np.zeros(len(np_ptr) - 1, dtype=np.bool_)
    part = np.empty(m, dtype=np.int64)
    out = np.empty(m, dtype=np.int64)
    dist = np.empty(m)
    for r in range(ruins.shape[0]):
        kind = ruins[r, 0]
        c0 = ruins[r, 1] % m
        size = min(max(ruins[r, 2], 2), m - 1)
        for t in range(m):
            removed[best[t]] = False
        if kind % 2 == 0:
            for t in range(size):
                removed[best[(c0 + t) % m]] = True
        else:
            x = best[c0]
            for t in range(m):
                dist[t] = cost[x, best[t]]
            idx = np.argsort(dist, kind="mergesort")
            for t in range(size):
                removed[best[idx[t]]] = True
            removed[x] = True
        n_p = 0
        for t in range(m):
            if not removed[best[t]]:
                part[n_p] = best[t]
                n_p += 1
        for t in range(m):
            x = best[t]
            if not removed[x]:
                continue
            pick = n_p  # the end
            add = cost[start if n_p == 0 else part[n_p - 1], x]
            for k in range(n_p):
                u = start if k == 0 else part[k - 1]
                v = part[k]
                d = cost[u, x] + cost[x, v] - cost[u, v]
                if d < add - 1e-12:
                    add = d
                    pick = k
            for k in range(n_p, pick, -1):
                part[k] = part[k - 1]
            part[pick] = x
            n_p += 1
        for t in range(m):
            out[t] = part[t]
        c = skip_cost(out, start, cost, np_ptr, np_pl, pl_ptr, pl_node, post, col, pl_obj,
                      truepl)
        if c < best_c - 1e-9 * (1.0 + abs(best_c)):
            best[:] = out
            best_c = c
            accepted += 1
    return best, best_c, accepted


@numba.njit(cache=True)
def kick_skip(order: np.ndarray, start: int, cost: np.ndarray, np_ptr: np.ndarray,
              np_pl: np.ndarray, pl_ptr: np.ndarray, pl_node: np.ndarray, post: np.ndarray,
              col: np.ndarray, pl_obj: np.ndarray, truepl: np.ndarray, cuts: np.ndarray,
              max_moves: int) -> tuple:  # pragma: no cover
    """As :func:`kick_path` (double-bridge kicks, each followed by :func:`improve_path` on
    path length), but a kicked local optimum is kept when its :func:`skip_cost` on the sampled
    arrangements is lower by more than a relative ``1e-9``: a search over short paths for
    the one of least closed-loop cost. Returns ``(order, skip cost, accepted kicks)``."""
    m = len(order)
    best = improve_path(order, start, cost, max_moves)[0]
    best_c = skip_cost(best, start, cost, np_ptr, np_pl, pl_ptr, pl_node, post, col, pl_obj,
                       truepl)
    accepted = 0
    if m < 4:
        return best, best_c, accepted
    cand = np.empty(m, dtype=np.int64)
    for r in range(cuts.shape[0]):
        if not _double_bridge(best, cuts[r], cand):
            continue
        out = improve_path(cand, start, cost, max_moves)[0]
        sc = skip_cost(out, start, cost, np_ptr, np_pl, pl_ptr, pl_node, post, col, pl_obj,
                       truepl)
        if sc < best_c - 1e-9 * (1.0 + abs(best_c)):
            best = out
            best_c = sc
            accepted += 1
    return best, best_c, accepted
