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

The functions are written for ``numba.njit`` (compiled by :mod:`sh_opt.exact._kernel`);
:func:`placement_tables` precomputes the per-placement distances they use.
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["placement_tables", "distance_bound", "pair_bound", "state_bound"]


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
def state_bound(  # pragma: no cover
    cur, post, pl_obj, pl_dist, pair_path, obj_first, obj_count, found, n_obj, order, cdf
):
    """The larger of :func:`distance_bound` and :func:`pair_bound`."""
    h = distance_bound(cur, post, pl_obj, pl_dist, found, n_obj, order, cdf)
    h2 = pair_bound(cur, post, obj_first, obj_count, pair_path, found, n_obj)
    return h if h >= h2 else h2
