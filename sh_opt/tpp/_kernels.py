"""Compiled kernels of the TPP solver (numba; imported on first use).

:func:`purchase_costs` is the greedy purchase of many visited sets at once (the inner loop of
every local search, :meth:`sh_opt.tpp._tour.PurchaseTable.cost`): per set and product, the
markets in price order until the demand is met, so a set costs the markets it reads, not a
cumulative sum over all of them.

:func:`min_cut` replaces scipy's ``maximum_flow`` in :meth:`sh_opt.tpp._formulation.Model.separate`:
the separation calls it once per candidate node (``gsec``) and once per product (``conn``), up
to 50-100 times per LP point and ten thousand times per solve, and on graphs of 50-100 nodes
the construction of scipy's sparse graphs and flow results cost more than the flows
themselves (measured in ``formulations/tpp.md``, "Faster separation").

The graph is a dense ``(n, n)`` capacity matrix (the support graph has ``n`` of at most a few
hundred nodes). An undirected edge of capacity ``c`` is the two arcs ``i -> j`` and ``j -> i``
of capacity ``c`` each, so ``cap`` is symmetric on the edges, while a directed arc (to a
super-sink) has ``cap[i, t] > 0 = cap[t, i]``. The algorithm is Edmonds-Karp (shortest
augmenting paths by breadth-first search; every augmentation saturates an arc, so it ends after
at most ``O(n m)`` augmentations whatever the real capacities), stopped as soon as the flow
reaches ``stop_at`` (the separation only asks whether the cut is below a threshold).
"""

from __future__ import annotations

import numba
import numpy as np

__all__ = ["min_cut", "purchase_costs"]

_EPS = 1e-12  # a residual capacity above this is an arc of the residual graph


@numba.njit(cache=True)
def _min_cut(cap, s, t, stop_at, sink_side):  # pragma: no cover - compiled
    n = cap.shape[0]
    res = cap.copy()
    parent = np.empty(n, np.int64)
    queue = np.empty(n, np.int64)
    flow = 0.0
    while flow < stop_at:
        parent[:] = -1
        parent[s] = s
        head, tail = 0, 1
        queue[0] = s
        while head < tail and parent[t] < 0:
            u = queue[head]
            head += 1
            for v in range(n):
                if parent[v] < 0 and res[u, v] > _EPS:
                    parent[v] = u
                    queue[tail] = v
                    tail += 1
        if parent[t] < 0:
            break
        b = np.inf
        v = t
        while v != s:
            u = parent[v]
            if res[u, v] < b:
                b = res[u, v]
            v = u
        v = t
        while v != s:
            u = parent[v]
            res[u, v] -= b
            res[v, u] += b
            v = u
        flow += b
    # the smallest sink side: the nodes that reach t in the residual graph
    sink_side[:] = False
    sink_side[t] = True
    queue[0] = t
    head, tail = 0, 1
    while head < tail:
        v = queue[head]
        head += 1
        for w in range(n):
            if not sink_side[w] and res[w, v] > _EPS:
                sink_side[w] = True
                queue[tail] = w
                tail += 1
    return flow


def min_cut(cap: np.ndarray, s: int, t: int, stop_at: float = np.inf) -> tuple[float, np.ndarray]:
    """A maximum ``s``-``t`` flow value and the smallest sink side of a minimum cut.

    Parameters
    ----------
    cap : numpy.ndarray
        ``(n, n)`` non-negative arc capacities (``float64``; symmetric for undirected edges).
    s, t : int
        Source and sink (``s != t``).
    stop_at : float
        Stop augmenting once the flow reaches this value: the returned value is then
        ``>= stop_at`` (not necessarily the maximum) and the side is not a minimum cut.

    Returns
    -------
    flow : float
        The maximum flow value (or a value ``>= stop_at``).
    sink_side : numpy.ndarray
        Boolean mask of the nodes that reach ``t`` in the final residual graph: when
        ``flow < stop_at`` this is the smallest sink side of a minimum cut, whose capacity
        (``cap`` summed from outside to inside) equals ``flow``.
    """
    cap = np.ascontiguousarray(cap, dtype=np.float64)
    side = np.zeros(cap.shape[0], np.bool_)
    flow = _min_cut(cap, int(s), int(t), float(stop_at), side)
    return float(flow), side


@numba.njit(cache=True)
def _purchase_costs(masks, order, u, p, d, out):  # pragma: no cover - compiled
    nb, nk, nm = masks.shape[0], order.shape[0], order.shape[1]
    for b in range(nb):
        total = 0.0
        for k in range(nk):
            need = d[k]
            for j in range(nm):
                uu = u[k, j]
                if uu <= 0.0:  # not offered here
                    continue
                if masks[b, order[k, j]]:
                    t = need if need < uu else uu
                    total += t * p[k, j]
                    need -= t
                    if need <= 0.0:
                        break
            if need > 1e-9:
                total = np.inf
                break
        out[b] = total


def purchase_costs(masks: np.ndarray, order: np.ndarray, u: np.ndarray, p: np.ndarray,
                   d: np.ndarray) -> np.ndarray:
    """Greedy purchase cost of each visited set (``inf`` if some demand cannot be met).

    Parameters
    ----------
    masks : numpy.ndarray
        ``(B, n)`` booleans, one visited set per row.
    order, u, p : numpy.ndarray
        ``(K, n)``: per product the markets by increasing price (``u = 0`` where the
        product is not offered), their quantities ``min(q, d)`` and prices in that order.
    d : numpy.ndarray
        ``(K,)`` demands.
    """
    out = np.empty(len(masks))
    _purchase_costs(np.ascontiguousarray(masks, dtype=np.bool_),
                    np.ascontiguousarray(order, dtype=np.int64),
                    np.ascontiguousarray(u, dtype=np.float64),
                    np.ascontiguousarray(p, dtype=np.float64),
                    np.ascontiguousarray(d, dtype=np.float64), out)
    return out
