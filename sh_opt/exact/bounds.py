"""Admissible lower bounds on the optimal expected remaining cost of a hunt state.

A state is the robot's node ``c`` and the posterior over the unfound objects' placements. Every
bound here is at most the expected cost of *any* policy from the state, because it is at most
the expected cost of the clairvoyant (perfect-information) robot, which knows the arrangement:
for every arrangement, a real policy's path from ``c`` visits a node of each unfound object's
true placement, so it is at least as long as the shortest such path. The proofs are in
``formulations/optimal.md``.

``distance_bound``
    :math:`E[\\max_o D_o]`, where :math:`D_o` is the distance from ``c`` to the nearest node of
    object ``o``'s true placement; the objects are independent, so the distribution of the
    maximum is the product of the distribution functions.
``pair_bound``
    :math:`\\max_{o < o'} E[P_{o o'}]`, where :math:`P_{o o'}` is the shortest path from ``c``
    that sees both ``o`` and ``o'`` (the perfect-information cost of the two-object hunt).
``offline_bound``
    The expected perfect-information cost itself, over the unfound objects with single-node
    placements that fit its tables (Held--Karp paths over transversals, ``held_karp_paths``).
``single_object_value``
    Not a bound: the exact optimum when one object with at most 4 live single-node
    placements is left (the best fixed order of its nodes).
``state_bound``
    The best of these for a state.

The functions are written for ``numba.njit`` (compiled by :mod:`sh_opt.exact._kernel`);
:func:`placement_tables` precomputes the per-placement distances they use.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = [
    "placement_tables", "distance_bound", "pair_bound", "transversal_radix", "held_karp_paths",
    "offline_bound", "single_object_value", "state_bound",
]


def placement_tables(
    cost: np.ndarray, pl_nodes: list[tuple[int, ...]]
) -> tuple[np.ndarray, np.ndarray]:
    """Distances from every node to every placement and to every pair of placements.

    Parameters
    ----------
    cost : numpy.ndarray
        ``(L, L)`` metric travel costs between the solver's nodes.
    pl_nodes : list of tuple of int
        The nodes of each placement (solver indices).

    Returns
    -------
    pl_dist : numpy.ndarray
        ``(L, P)``: cost from each node to the nearest node of each placement.
    pair_path : numpy.ndarray
        ``(L, P, P)``: cost of the shortest path from each node that visits a node of both
        placements (in either order).
    """
    n_pl = len(pl_nodes)
    n = cost.shape[0]
    pl_dist = np.empty((n, n_pl))
    # via[c, j, b]: cost from c through a node of placement j to node b
    via = np.empty((n, n_pl, n))
    for j, nodes in enumerate(pl_nodes):
        idx = np.array(nodes, dtype=np.int64)
        pl_dist[:, j] = cost[:, idx].min(axis=1)
        via[:, j, :] = (cost[:, idx][:, :, None] + cost[idx, :][None, :, :]).min(axis=1)
    pair_path = np.empty((n, n_pl, n_pl))
    for j2, nodes in enumerate(pl_nodes):
        idx = np.array(nodes, dtype=np.int64)
        # first j, then a node of j2
        pair_path[:, :, j2] = via[:, :, idx].min(axis=2)
    pair_path = np.minimum(pair_path, pair_path.transpose(0, 2, 1))
    return pl_dist, pair_path


@njit(cache=True)
def distance_bound(cur, post, pl_obj, pl_dist, found, n_obj, order, cdf):  # pragma: no cover
    """:math:`E[\\max_o D_o]` over the unfound objects (see the module docstring).

    Parameters
    ----------
    cur : int
        The robot's node.
    post : numpy.ndarray
        Posterior of every placement (0 for eliminated placements and found objects).
    pl_obj, pl_dist : numpy.ndarray
        Object of each placement; distances from :func:`placement_tables`.
    found, n_obj : int
        Bitmask of the found objects; number of objects.
    order, cdf : numpy.ndarray
        Scratch (``int64`` per placement, ``float64`` per object).

    Returns
    -------
    float
        The bound; 0 when every object is found.
    """
    m = 0
    for j in range(len(post)):
        if post[j] > 0.0:
            # insertion sort by distance
            d = pl_dist[cur, j]
            i = m
            while i > 0 and pl_dist[cur, order[i - 1]] > d:
                order[i] = order[i - 1]
                i -= 1
            order[i] = j
            m += 1
    if m == 0:
        return 0.0
    cdf[:] = 0.0
    g_old = 0.0
    total = 0.0
    for r in range(m):
        j = order[r]
        cdf[pl_obj[j]] += post[j]
        g = 1.0
        for k in range(n_obj):
            if not (found >> k) & 1:
                g *= min(cdf[k], 1.0)
        total += pl_dist[cur, j] * (g - g_old)
        g_old = g
    return total


@njit(cache=True)
def pair_bound(cur, post, obj_first, obj_count, pair_path, found, n_obj):  # pragma: no cover
    """:math:`\\max_{o<o'} E[P_{oo'}]` over pairs of unfound objects (0 if fewer than two)."""
    best = 0.0
    for a in range(n_obj):
        if (found >> a) & 1:
            continue
        for b in range(a + 1, n_obj):
            if (found >> b) & 1:
                continue
            s = 0.0
            for ja in range(obj_first[a], obj_first[a] + obj_count[a]):
                pa = post[ja]
                if pa <= 0.0:
                    continue
                for jb in range(obj_first[b], obj_first[b] + obj_count[b]):
                    pb = post[jb]
                    if pb > 0.0:
                        s += pa * pb * pair_path[cur, ja, jb]
            if s > best:
                best = s
    return best


@njit(cache=True)
def state_bound(cur, post, found, pb, sc):  # pragma: no cover
    """The best of the bounds for a state (``pb``, ``sc`` as in :mod:`sh_opt.exact._kernel`).

    The exact value when one object is left (:func:`single_object_value`). Else the
    perfect-information bound (:func:`offline_bound`); it dominates the other two when it
    covers every unfound object. Otherwise the largest of the three.
    """
    obj_first, obj_count = pb.obj_first, pb.obj_count
    n_obj = pb.n_obj
    value, _ = single_object_value(cur, post, found, pb, sc.order1, sc.best_order)
    if value >= 0.0:
        return value
    h, covered = offline_bound(cur, post, found, pb.cost, pb.hk, pb.stride, obj_first, obj_count,
                               pb.pl_node, pb.max_arrangements, sc.lst, sc.cnt, sc.idx, sc.pos)
    if covered:
        return h
    h1 = distance_bound(cur, post, pb.pl_obj, pb.pl_dist, found, n_obj, sc.sort_buf, sc.cdf)
    h2 = pair_bound(cur, post, obj_first, obj_count, pb.pair_path, found, n_obj)
    return max(h, h1, h2)


def transversal_radix(obj_count: np.ndarray, obj_single: np.ndarray, max_entries: int):
    """Mixed-radix layout of the Held–Karp table over *transversals*.

    A transversal picks at most one placement for each of the single-node-placement objects it
    covers; object ``o`` contributes the digit ``0`` (absent) or ``1 + `` its placement index.
    Objects are covered in order while the table stays within ``max_entries`` floats; the
    others (and every multi-node-placement object) get radix 1, i.e. are left out of the bound.

    Returns
    -------
    stride : numpy.ndarray
        ``int64`` stride of each object's digit (0 if the object is left out).
    size : int
        Number of transversals.
    """
    stride = np.zeros(len(obj_count), dtype=np.int64)
    size = 1
    for k, (c, single) in enumerate(zip(obj_count, obj_single, strict=True)):
        if single and size * (c + 1) * len(obj_count) <= max_entries:
            stride[k] = size
            size *= int(c) + 1
    return stride, size


@njit(cache=True)
def held_karp_paths(cost, stride, size, obj_first, obj_count, pl_node):  # pragma: no cover
    """Shortest open paths through transversals: ``H[t, f]`` starts at object ``f``'s node.

    ``H[t, f]`` is the least cost of a path that starts at the node of ``f``'s placement in
    transversal ``t`` and visits the nodes of all its placements (Held–Karp DP over the
    transversals, see :func:`transversal_radix`); ``inf`` where ``f`` is not in ``t``.
    """
    n_obj = len(stride)
    h = np.full((size, n_obj), np.inf)
    digit = np.zeros(n_obj, dtype=np.int64)
    for t in range(1, size):
        for k in range(n_obj):  # decode the digits
            digit[k] = (t // stride[k]) % (obj_count[k] + 1) if stride[k] > 0 else 0
        for f in range(n_obj):
            if digit[f] == 0:
                continue
            rest = t - stride[f] * digit[f]
            if rest == 0:
                h[t, f] = 0.0
                continue
            a = pl_node[obj_first[f] + digit[f] - 1]
            best = np.inf
            for g in range(n_obj):
                if g != f and digit[g] > 0:
                    v = cost[a, pl_node[obj_first[g] + digit[g] - 1]] + h[rest, g]
                    if v < best:
                        best = v
            h[t, f] = best
    return h


@njit(cache=True)
def offline_bound(  # pragma: no cover
    cur, post, found, cost, hk, stride, obj_first, obj_count, pl_node, cap, lst, cnt, idx, pos
):
    """Expected perfect-information cost of the covered objects still unfound.

    :math:`E[\\min_f (e_{c f} + H[t, f])]` over the joint posterior of the transversal ``t``
    of true placements of the unfound objects covered by the table (objects are independent,
    so the joint posterior is the product). Objects are taken in order while the joint has at
    most ``cap`` outcomes; the rest are left out (a bound on fewer objects is still a bound).
    Returns ``(bound, every unfound object included)``. ``lst``, ``cnt``, ``idx``, ``pos`` are
    scratch.
    """
    no = 0
    n_arr = 1
    complete = True
    for k in range(len(obj_first)):
        if (found >> k) & 1:
            continue
        c = 0
        for j in range(obj_first[k], obj_first[k] + obj_count[k]):
            if post[j] > 0.0:
                c += 1
        if stride[k] == 0 or n_arr * c > cap:
            complete = False
            continue
        c = 0
        for j in range(obj_first[k], obj_first[k] + obj_count[k]):
            if post[j] > 0.0:
                lst[no, c] = j
                c += 1
        cnt[no] = c
        idx[no] = k
        n_arr *= c
        no += 1
    if no == 0:
        return 0.0, complete
    pos[:no] = 0  # odometer over the placements of the included objects
    total = 0.0
    for _ in range(n_arr):
        t = 0
        p = 1.0
        for r in range(no):
            j = lst[r, pos[r]]
            p *= post[j]
            k = idx[r]
            t += stride[k] * (j - obj_first[k] + 1)
        best = np.inf
        for r in range(no):
            v = cost[cur, pl_node[lst[r, pos[r]]]] + hk[t, idx[r]]
            if v < best:
                best = v
        total += p * best
        r = 0
        while r < no:
            pos[r] += 1
            if pos[r] < cnt[r]:
                break
            pos[r] = 0
            r += 1
    return total, complete


@njit(cache=True)
def single_object_value(cur, post, found, pb, order, best_order):  # pragma: no cover
    """Exact optimum when one object is left with at most 4 live single-node placements.

    With one object left, what the robot learns is only "not here", so the optimal policy is a
    fixed order of the live nodes: the least
    :math:`\\sum_i e_{n_{i-1} n_i} (1 - \\sum_{k<i} p_k)` over the orders (at most 24).

    Returns
    -------
    (float, int)
        The value and the first node of a best order, or ``(-1.0, -1)`` if not applicable.
        ``order`` and ``best_order`` are scratch (at least 4 ints).
    """
    cost, obj_first, obj_count, pl_node = pb.cost, pb.obj_first, pb.obj_count, pb.pl_node
    k = -1
    for o in range(pb.n_obj):
        if not (found >> o) & 1:
            if k >= 0:
                return -1.0, -1
            k = o
    c = 0
    for j in range(obj_first[k], obj_first[k] + obj_count[k]):
        if post[j] > 0.0:
            if pl_node[j] < 0 or c == 4:
                return -1.0, -1
            order[c] = j
            c += 1
    best = np.inf
    n_codes = c**c
    for code in range(n_codes):  # every tuple; keep the permutations
        used = 0
        x = code
        ok = True
        for i in range(c):
            d = x % c
            x //= c
            if (used >> d) & 1:
                ok = False
                break
            used |= 1 << d
            best_order[4 + i] = d
        if not ok:
            continue
        here, left, total = cur, 1.0, 0.0
        for i in range(c):
            j = order[best_order[4 + i]]
            total += left * cost[here, pl_node[j]]
            left -= post[j]
            here = pl_node[j]
        if total < best:
            best = total
            best_order[0] = pl_node[order[best_order[4]]]
    return best, best_order[0]
