"""Tour helpers for the TPP solver: incumbents by local search, and cycle extraction.

These give upper bounds only; optimality always comes from the MILP in :mod:`._milp`.

Every loop here is bounded twice (issue 8): it checks a ``deadline`` (a
:func:`time.perf_counter` value) between moves, and a move is taken only if it improves by
more than a relative tolerance (:data:`REL_TOL` times the size of the quantities compared),
so rounding noise on huge costs (a coordinate of ``1e20``) can never make two moves undo
each other forever: each accepted move lowers the exact (real-valued) length, of which there
are finitely many values.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["REL_TOL", "PurchaseTable", "cycle_from_edges", "improve_route", "improve_tpp",
           "route_length"]

REL_TOL = 1e-9
"""A move must gain more than ``REL_TOL * max(|old|, |new|)`` to be taken."""


def _better(new: float, old: float) -> bool:
    """Whether ``new`` is smaller than ``old`` by more than the relative tolerance."""
    return new < old - REL_TOL * max(abs(old), abs(new))


def route_length(route: list[int], d: np.ndarray, closed: bool) -> float:
    """Length of ``route`` under the matrix ``d`` (closing leg included if ``closed``)."""
    r = np.asarray(route, dtype=np.int64)
    total = math.fsum(d[r[:-1], r[1:]].tolist())
    if closed and len(route) > 1:
        total += float(d[route[-1], route[0]])
    return total


def _nearest_neighbour(nodes: list[int], d: np.ndarray) -> list[int]:
    route, rest = [nodes[0]], list(nodes[1:])
    while rest:
        row = d[route[-1], rest]
        k = int(np.argmin(row))
        route.append(rest.pop(k))
    return route


def improve_route(nodes: list[int], d: np.ndarray, closed: bool, *,
                  deadline: float = math.inf, keep_order: bool = False) -> list[int]:
    """A good route through ``nodes`` from ``nodes[0]`` (2-opt and or-opt, local optimum).

    Parameters
    ----------
    nodes : list of int
        The nodes to visit; ``nodes[0]`` is the fixed first node (depot or start).
    d : numpy.ndarray
        Symmetric distance matrix.
    closed : bool
        Closed tour (return to ``nodes[0]``) or open path (free end).
    deadline : float
        :func:`time.perf_counter` time after which the current route is returned as is.
    keep_order : bool
        Start from ``nodes`` in the given order instead of a nearest-neighbour route.

    Returns
    -------
    list of int
        A permutation of the distinct ``nodes`` starting at ``nodes[0]``; unless the deadline
        passed, no 2-opt reversal and no single-node move shortens it by more than the
        relative tolerance :data:`REL_TOL`.
    """
    import time

    uniq = list(dict.fromkeys(int(v) for v in nodes))
    route = uniq if keep_order else _nearest_neighbour(uniq, d)
    m = len(route)
    if m <= 2:
        return route
    improved = True
    while improved and time.perf_counter() < deadline:
        improved = False
        r = np.asarray(route, dtype=np.int64)
        # 2-opt: reverse r[i..j] (j over a vector); next of j wraps on a closed tour
        for i in range(1, m - 1):
            j = np.arange(i + 1, m)
            a, b = r[i - 1], r[i]
            c = r[j]
            if closed:
                nx = r[(j + 1) % m]
                old = d[a, b] + d[c, nx]
                new = d[a, c] + d[b, nx]
            else:
                nx = r[np.minimum(j + 1, m - 1)]
                end = j == m - 1
                old = d[a, b] + np.where(end, 0.0, d[c, nx])
                new = d[a, c] + np.where(end, 0.0, d[b, nx])
            k = int(np.argmin(new - old))
            if _better(float(new[k]), float(old[k])):
                jj = int(j[k])
                r[i : jj + 1] = r[i : jj + 1][::-1].copy()
                improved = True
        route = r.tolist()
        if time.perf_counter() >= deadline:
            break
        # or-opt: move one node to its best other position
        for i in range(1, m):
            node = route[i]
            trial = route[:i] + route[i + 1 :]
            prev, nxt = trial[i - 1], _after(trial, i - 1, closed)
            a = np.asarray(trial, dtype=np.int64)  # insert between a[p-1] and a[p], p >= 1
            pos = np.arange(1, m)
            left = a[pos - 1]
            # compare whole sums (new legs vs old legs), never differences of huge terms
            stay = d[prev, nxt] if nxt is not None else 0.0
            if closed:
                right = a[pos % (m - 1)]
                new = d[left, node] + d[node, right] + stay
                old = d[left, right] + d[prev, node] + (d[node, nxt] if nxt is not None else 0.0)
            else:
                right = a[np.minimum(pos, m - 2)]
                end = pos == m - 1
                new = d[left, node] + np.where(end, 0.0, d[node, right]) + stay
                old = (np.where(end, 0.0, d[left, right]) + d[prev, node]
                       + (d[node, nxt] if nxt is not None else 0.0))
            new = np.where(pos == i, np.inf, new)
            k = int(np.argmin(new - old))
            if _better(float(new[k]), float(old[k])):
                p = int(pos[k])
                route, improved = trial[:p] + [node] + trial[p:], True
            if time.perf_counter() >= deadline:
                break
    return route


def _after(route: list[int], pos: int, closed: bool) -> int | None:
    """The node after ``route[pos]`` (the first one on a closed tour; ``None`` at an open end)."""
    if pos + 1 < len(route):
        return route[pos + 1]
    return route[0] if closed else None


class PurchaseTable:
    """Vectorised cheapest purchase: the cost of buying every demand at a set of markets.

    For a visited set the purchase is a fractional knapsack per product with integer data,
    solved by buying at the cheapest visited market first
    (:func:`sh_opt.tpp.model.greedy_purchase`); here it is computed for many visited sets at
    once (markets sorted once by price per product; the compiled loop
    :func:`sh_opt.tpp._kernels.purchase_costs` reads, per set and product, the markets in
    price order until the demand is met).

    Parameters
    ----------
    price, quantity : numpy.ndarray
        ``(n, K)`` prices (``inf`` where not offered) and quantities.
    demand : numpy.ndarray
        ``(K,)`` demands.
    """

    def __init__(self, price: np.ndarray, quantity: np.ndarray, demand: np.ndarray):
        self.n, self.k = price.shape
        keep = np.flatnonzero(np.asarray(demand) > 0)
        q = np.asarray(quantity, dtype=float)[:, keep]
        d = np.asarray(demand, dtype=float)[keep]
        u = np.minimum(q, d[None, :]) * (q > 0)
        p = np.where(u > 0, np.asarray(price, dtype=float)[:, keep], 0.0)
        sort_key = np.where(u > 0, p, np.inf)
        self.order = np.argsort(sort_key, axis=0, kind="stable").T  # (K', n)
        self.u = np.take_along_axis(u.T, self.order, axis=1)  # (K', n) sorted by price
        self.p = np.take_along_axis(p.T, self.order, axis=1)
        self.d = d
        self.products = keep
        self.u_orig = u  # (n, K') unsorted, for shortfalls

    def cost(self, masks: np.ndarray, deadline: float = math.inf) -> np.ndarray:
        """Purchase cost of each visited set (rows of a bool ``(B, n)`` array; ``inf`` if some
        demand cannot be met). Computed in chunks of about 1e5 numbers (cache-sized, no huge
        temporaries); rows not reached by ``deadline`` come back as ``inf``."""
        import time

        masks = np.atleast_2d(masks)
        if len(self.d) == 0:
            return np.zeros(len(masks))
        step = max(1, 100_000 // max(1, self.u.size))
        if len(masks) <= step:
            return self._cost(masks)
        out = np.full(len(masks), np.inf)
        for s in range(0, len(masks), step):
            if time.perf_counter() > deadline:
                break
            out[s : s + step] = self._cost(masks[s : s + step])
        return out

    def _cost(self, masks: np.ndarray) -> np.ndarray:
        from ._kernels import purchase_costs  # numba, compiled on first use

        return purchase_costs(masks, self.order, self.u, self.p, self.d)

    def plan(self, mask: np.ndarray) -> np.ndarray | None:
        """Units bought, ``(n, K)`` in the original product order, or ``None`` if infeasible."""
        avail = self.u * mask[self.order]
        cum = np.cumsum(avail, axis=1)
        if np.any(cum[:, -1] < self.d - 1e-9):
            return None
        take = np.clip(self.d[:, None] - (cum - avail), 0.0, avail)
        out = np.zeros((self.n, self.k))
        rows = np.zeros_like(take)
        np.put_along_axis(rows, self.order, take, axis=1)
        out[:, self.products] = rows.T
        return out


def _insertion(route: list[int], w: np.ndarray, d: np.ndarray,
               closed: bool) -> tuple[np.ndarray, np.ndarray]:
    """Cheapest insertion cost of each node of ``w`` into ``route`` (not at the front)."""
    r = np.asarray(route, dtype=np.int64)
    left = r
    if closed:
        right = np.roll(r, -1)
        delta = d[left][:, w] + d[w][:, right].T - d[left, right][:, None]
    else:
        right = np.append(r[1:], -1)
        base = d[left][:, w]  # (m, |w|): append after route[k]
        inner = np.where((right >= 0)[:, None],
                         d[w][:, np.maximum(right, 0)].T - d[left, np.maximum(right, 0)][:, None],
                         0.0)
        delta = base + inner
    return delta.min(axis=0), delta.argmin(axis=0)


def _shortfall(table: PurchaseTable, masks: np.ndarray) -> np.ndarray:
    """Units of demand that each visited set (rows of ``masks``) cannot supply, summed."""
    have = masks.astype(float) @ table.u_orig  # (B, K')
    return np.maximum(table.d[None, :] - have, 0.0).sum(axis=1)


def _repair(route: list[int], mask: np.ndarray, d: np.ndarray, table: PurchaseTable,
            cand: np.ndarray, closed: bool, deadline: float) -> list[int]:
    """Make an infeasible visited set feasible: insert, one at a time, the candidate market
    with the most shortfall removed per unit of insertion cost (cheapest position)."""
    import time

    short = float(_shortfall(table, mask[None, :])[0])
    while short > 1e-9 and time.perf_counter() < deadline:
        w = np.flatnonzero(cand & ~mask)
        if len(w) == 0:
            break
        masks = np.repeat(mask[None, :], len(w), axis=0)
        masks[np.arange(len(w)), w] = True
        gain = short - _shortfall(table, masks)
        if not np.any(gain > 1e-9):
            break
        ins, at = _insertion(route, w, d, closed)
        score = np.where(gain > 1e-9, gain / (np.maximum(ins, 0.0) + 1.0), -np.inf)
        k = int(np.argmax(score))
        route.insert(int(at[k]) + 1, int(w[k]))
        mask[int(w[k])] = True
        short -= float(gain[k])
    return route


def _best_swap(route: list[int], mask: np.ndarray, d: np.ndarray, table: PurchaseTable,
               cand: np.ndarray, closed: bool, rc: float,
               deadline: float) -> tuple[float, int, int, int] | None:
    """The best exchange of a visited market ``route[p]`` for an unvisited one ``j``.

    ``j`` goes to its cheapest position in the route without ``route[p]`` (the gap it left,
    or an old leg not touching it: the best of the three cheapest legs for ``j``, at most two
    of which touch ``route[p]``). Returns ``(total cost, p, j, insert after position)`` in
    the positions of the route without ``route[p]``, or ``None``.
    """
    m = len(route)
    w = np.flatnonzero(cand & ~mask)
    if m < 2 or len(w) == 0:
        return None
    r = np.asarray(route, dtype=np.int64)
    nleg = m if closed else m - 1
    left = r[:nleg]
    right = r[(np.arange(nleg) + 1) % m]
    ins = d[left][:, w] + d[w][:, right].T - d[left, right][:, None]  # (legs, |w|)
    if not closed:  # append after the last node
        ins = np.vstack([ins, d[r[-1], w][None, :]])
    legs = ins.shape[0]
    top = np.argsort(ins, axis=0, kind="stable")[: min(3, legs)]  # (<=3, |w|) leg indices
    p = np.arange(1, m)
    prev = r[p - 1]
    nxt_idx = (p + 1) % m if closed else np.minimum(p + 1, m - 1)
    nxt = r[nxt_idx]
    end = (p == m - 1) & (not closed)
    save = np.where(end, d[prev, r[p]], d[prev, r[p]] + d[r[p], nxt] - d[prev, nxt])
    # insertion of j into the gap left by route[p]: between prev and nxt (or after prev)
    gap = np.where(end[:, None], d[prev][:, w],
                   d[prev][:, w] + d[w][:, nxt].T - d[prev, nxt][:, None])  # (m-1, |w|)
    best = gap.copy()
    where = np.repeat((p - 1)[:, None], len(w), axis=1)  # after prev = position p-1
    # legs touching route[p]: leg p-1 (prev -> r[p]) and leg p (r[p] -> nxt)
    for t in range(top.shape[0]):
        leg = top[t]  # (|w|,)
        val = ins[leg, np.arange(len(w))]
        touch = (leg[None, :] == (p - 1)[:, None]) | (leg[None, :] == p[:, None])
        ok = ~touch & (val[None, :] < best)
        best = np.where(ok, val[None, :], best)
        # leg ell inserts after route[ell]; in the route without route[p], positions after
        # p shift down by one
        pos = np.where(leg[None, :] > p[:, None] - 1, leg[None, :] - 1, leg[None, :])
        pos = np.where(leg[None, :] < p[:, None], leg[None, :], pos)
        where = np.where(ok, pos, where)
    route_cost = rc - save[:, None] + best  # (m-1, |w|)
    masks = np.repeat(mask[None, :], (m - 1) * len(w), axis=0).reshape(m - 1, len(w), -1)
    masks[np.arange(m - 1)[:, None], :, r[p][:, None]] = False
    masks[:, np.arange(len(w)), w] = True
    pc = table.cost(masks.reshape((m - 1) * len(w), -1), deadline).reshape(m - 1, len(w))
    tot = route_cost + pc
    flat = int(np.argmin(tot))
    a, b = divmod(flat, len(w))
    if not math.isfinite(float(tot[a, b])):
        return None
    return float(tot[a, b]), int(p[a]), int(w[b]), int(where[a, b])


def improve_tpp(route: list[int], d: np.ndarray, table: PurchaseTable, closed: bool, *,
                candidates: np.ndarray | None = None, deadline: float = math.inf,
                max_moves: int = 10_000, swap: bool = True) -> tuple[list[int], float, float]:
    """Local search on the visited set: drop and add markets while the total cost falls.

    Starting from ``route`` (``route[0]`` the depot), repeatedly takes the best of: dropping
    a visited market (shortcut) and inserting an unvisited one at its cheapest position;
    the purchase cost of each candidate set comes from :meth:`PurchaseTable.cost`. When no
    move improves, the route is re-optimised (2-opt, or-opt) and the search goes on if that
    shortened it. Every step checks ``deadline``; every move must improve by more than the
    relative tolerance, so the number of moves is finite.

    With ``swap=True`` a third move exchanges a visited market for an unvisited one (the
    move that a capacitated product needs when neither a drop nor an add pays alone); it is
    tried only when no drop or add improves. An infeasible start (a visited set that cannot
    supply every demand) is first repaired by inserting markets (:func:`_repair`).

    Returns
    -------
    route, routing_cost, purchase_cost
        The improved route and its two costs (``inf`` purchase if no feasible set was seen).
    """
    import time

    n = len(d)
    cand = np.ones(n, bool) if candidates is None else np.asarray(candidates, bool).copy()
    route = improve_route(route, d, closed, deadline=deadline, keep_order=True)
    mask = np.zeros(n, bool)
    mask[route] = True
    pc = float(table.cost(mask[None, :])[0])
    if not math.isfinite(pc):
        route = _repair(list(route), mask, d, table, cand, closed, deadline)
        route = improve_route(route, d, closed, deadline=deadline, keep_order=True)
        pc = float(table.cost(mask[None, :])[0])
    rc = route_length(route, d, closed)
    for _ in range(max_moves):
        if time.perf_counter() >= deadline:
            break
        total = rc + pc
        best_total, best_move = total, None
        m = len(route)
        if m > 1:  # drop route[p], p >= 1
            r = np.asarray(route, dtype=np.int64)
            p = np.arange(1, m)
            prev = r[p - 1]
            nxt = r[(p + 1) % m] if closed else r[np.minimum(p + 1, m - 1)]
            save = d[prev, r[p]] + d[r[p], nxt] - d[prev, nxt]
            if not closed:
                end = p == m - 1
                save = np.where(end, d[prev, r[p]], save)
            masks = np.repeat(mask[None, :], m - 1, axis=0)
            masks[np.arange(m - 1), r[p]] = False
            tot = rc - save + table.cost(masks, deadline)
            k = int(np.argmin(tot))
            if _better(float(tot[k]), best_total):
                best_total, best_move = float(tot[k]), ("drop", int(p[k]))
        w = np.flatnonzero(cand & ~mask)
        if len(w):
            ins, at = _insertion(route, w, d, closed)
            masks = np.repeat(mask[None, :], len(w), axis=0)
            masks[np.arange(len(w)), w] = True
            tot = rc + ins + table.cost(masks, deadline)
            k = int(np.argmin(tot))
            if _better(float(tot[k]), best_total):
                best_total, best_move = float(tot[k]), ("add", int(w[k]), int(at[k]))
        if best_move is None and swap:
            sw = _best_swap(route, mask, d, table, cand, closed, rc, deadline)
            if sw is not None and _better(sw[0], best_total):
                best_total, best_move = sw[0], ("swap", sw[1], sw[2], sw[3])
        if best_move is None:  # stuck: re-optimise the route, go on if it got shorter
            new_route = improve_route(route, d, closed, deadline=deadline, keep_order=True)
            new_rc = route_length(new_route, d, closed)
            if not _better(new_rc, rc):
                break
            route, rc = new_route, new_rc
            continue
        if best_move[0] == "drop":
            v = route.pop(best_move[1])
            mask[v] = False
        elif best_move[0] == "swap":
            _, p_out, v, after = best_move
            mask[route.pop(p_out)] = False
            route.insert(after + 1, v)
            mask[v] = True
        else:
            _, v, after = best_move
            route.insert(after + 1, v)
            mask[v] = True
        rc = route_length(route, d, closed)
        pc = float(table.cost(mask[None, :])[0])
    return route, rc, pc


def kick_search(route: list[int], d: np.ndarray, table: PurchaseTable, closed: bool, *,
                weights: np.ndarray, kicks: int, seed: int = 0,
                deadline: float = math.inf) -> tuple[list[int], float, float]:
    """Iterated local search on the visited set: ``kicks`` times, from the best set so far,
    drop 1-3 random visited markets, add 1-3 random unvisited ones (drawn with probability
    proportional to ``weights``, e.g. an LP's ``y``), and run :func:`improve_tpp` from there;
    keep the result if it is cheaper.

    Deterministic for a given ``seed`` and bounded by ``kicks``, not by time (until
    ``deadline`` cuts it), so more time never gives a worse tour. Measured on
    CapEuclideo.100.50.95.5 (``formulations/tpp.md``, "tpp8"): about 10 ms a kick.

    Returns
    -------
    route, routing_cost, purchase_cost
        The best tour seen, starting with ``route`` itself (``route[0]`` the depot).
    """
    import time

    rng = np.random.default_rng(seed)
    root = route[0]
    n = len(d)
    best = list(route)
    mask = np.zeros(n, bool)
    mask[best] = True
    best_rc = route_length(best, d, closed)
    best_pc = float(table.cost(mask[None, :])[0])
    w = np.asarray(weights, float).copy()
    w[root] = 0.0
    for _ in range(kicks):
        if time.perf_counter() >= deadline:
            break
        visited = [v for v in best if v != root]
        outside = np.flatnonzero((w > 0) & ~np.isin(np.arange(n), best))
        n_drop = min(int(rng.integers(1, 4)), len(visited))
        n_add = min(int(rng.integers(1, 4)), len(outside))
        drop = set(rng.choice(visited, size=n_drop, replace=False).tolist()) if n_drop else set()
        add = (rng.choice(outside, size=n_add, replace=False,
                          p=w[outside] / w[outside].sum()).tolist() if n_add else [])
        start = [root] + [v for v in visited if v not in drop] + [int(v) for v in add]
        r, rc, pc = improve_tpp(start, d, table, closed, deadline=deadline)
        if math.isfinite(pc) and _better(rc + pc, best_rc + best_pc):
            best, best_rc, best_pc = r, rc, pc
    return best, best_rc, best_pc


def cycle_from_edges(root: int, edges: dict[tuple[int, int], int]) -> list[int]:
    """The node sequence of the cycle through ``root`` given edge multiplicities (i < j keys).

    A doubled edge ``root - j`` (multiplicity 2) is the two-node tour ``[root, j]``.
    """
    adj: dict[int, list[int]] = {}
    for (i, j), mult in edges.items():
        for _ in range(mult):
            adj.setdefault(i, []).append(j)
            adj.setdefault(j, []).append(i)
    if root not in adj:
        return [root]
    route, prev, cur = [root], None, root
    while True:
        options = sorted(adj[cur])
        if prev is None:
            nxt = options[0]
        else:
            rest = list(options)
            rest.remove(prev)
            nxt = rest[0]
        if nxt == root:
            break
        route.append(nxt)
        prev, cur = cur, nxt
        if len(route) > len(adj) + 1:  # pragma: no cover - guarded by the caller
            raise RuntimeError("edge set is not a single cycle")
    return route
