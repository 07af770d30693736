"""The TPP MILP on HiGHS: variables, rows, subtour-cut separation, MIP-start vectors.

See :mod:`sh_opt.tpp._milp` for the solve loop and ``formulations/tpp.md`` for the maths.
"""

from __future__ import annotations

import math
import os
import sys

import highspy
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, maximum_flow

from .model import greedy_purchase

__all__ = ["Model", "new_highs"]

_EPS = 1e-6
_FLOW_SCALE = 1_000_000

_quiet = False


def new_highs() -> highspy.Highs:
    """A Highs object; the first one of the process is made with stdout muted (banner)."""
    global _quiet
    if _quiet:
        return highspy.Highs()
    sys.stdout.flush()
    saved, null = os.dup(1), os.open(os.devnull, os.O_WRONLY)
    os.dup2(null, 1)
    try:
        return highspy.Highs()
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(null)
        _quiet = True


class Model:
    """One TPP as a HiGHS model (open paths through a dummy node), with its cut pool."""

    def __init__(self, d, root, price, quantity, demand, open_path):
        n = len(d)
        self.n_real, self.root, self.open = n, root, open_path
        self.dummy = n if open_path else None
        self.n = n + 1 if open_path else n
        dd = np.zeros((self.n, self.n))
        dd[:n, :n] = d
        self.d = dd
        iu, ju = np.triu_indices(self.n, 1)
        self.edges = list(zip(iu.tolist(), ju.tolist(), strict=True))
        self.eidx = {e: k for k, e in enumerate(self.edges)}
        self.ne = len(self.edges)
        self.yoff = self.ne
        self.offers = [(int(i), int(k)) for i, k in zip(*np.nonzero(quantity > 0), strict=True)
                       if demand[k] > 0]
        self.offer_index = {o: t for t, o in enumerate(self.offers)}
        self.zoff = self.ne + self.n
        self.price, self.quantity, self.demand = price, quantity, demand
        self.h = h = new_highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("random_seed", 0)
        h.setOptionValue("threads", 1)
        cost = np.concatenate([dd[iu, ju], np.zeros(self.n),
                               [price[i, k] for i, k in self.offers]])
        lb = np.zeros(len(cost))
        ub = np.ones(len(cost))
        for e, (i, j) in enumerate(self.edges):
            if open_path:
                if (i, j) == (min(root, n), max(root, n)):
                    lb[e], ub[e] = 1.0, 2.0
            elif root in (i, j):
                ub[e] = 2.0
        lb[self.yoff + root] = 1.0
        u = np.minimum(quantity, demand[None, :]) * (quantity > 0)
        short = u.sum(axis=0)[None, :] - u < demand[None, :]  # i is the only way to meet k
        for i in np.flatnonzero((short & (u > 0)).any(axis=1)):
            lb[self.yoff + int(i)] = 1.0
        if open_path:
            lb[self.yoff + self.dummy] = 1.0
        for t, (i, k) in enumerate(self.offers):
            ub[self.zoff + t] = float(min(quantity[i, k], demand[k]))
        h.addCols(len(cost), cost, lb, ub, 0, np.zeros(1, np.int32), np.zeros(0, np.int32),
                  np.zeros(0))
        rows: list[tuple[float, float, list[int], list[float]]] = []
        for v in range(self.n):  # degree
            idx = [self.eidx[(min(v, w), max(v, w))] for w in range(self.n) if w != v]
            rows.append((0.0, 0.0, idx + [self.yoff + v], [1.0] * len(idx) + [-2.0]))
        by_product: dict[int, list[int]] = {}
        for t, (i, k) in enumerate(self.offers):
            by_product.setdefault(k, []).append(t)
            rows.append((-math.inf, 0.0, [self.zoff + t, self.yoff + i],
                         [1.0, -float(min(quantity[i, k], demand[k]))]))
        for k, ts in sorted(by_product.items()):
            dk = float(demand[k])
            rows.append((dk, dk, [self.zoff + t for t in ts], [1.0] * len(ts)))
        self.add_rows(rows)
        self.foff = None
        self.cut_keys: set[tuple[frozenset[int], int]] = set()
        self.n_cuts = 0

    def add_rows(self, rows):
        if not rows:
            return
        lo = np.array([r[0] for r in rows])
        hi = np.array([r[1] for r in rows])
        starts = np.cumsum([0] + [len(r[2]) for r in rows[:-1]]).astype(np.int32)
        idx = np.concatenate([np.asarray(r[2], np.int32) for r in rows])
        val = np.concatenate([np.asarray(r[3], float) for r in rows])
        self.h.addRows(len(rows), lo, hi, len(idx), starts, idx, val)

    def add_flow(self) -> None:
        """Single-commodity flow rows: make every integer point one tour (no re-solves)."""
        n, root = self.n, self.root
        self.foff = self.h.getNumCol()
        arcs = [(i, j) for i, j in self.edges] + [(j, i) for i, j in self.edges]
        big = float(n - 1)
        self.h.addCols(len(arcs), np.zeros(len(arcs)), np.zeros(len(arcs)),
                       np.full(len(arcs), big), 0, np.zeros(1, np.int32),
                       np.zeros(0, np.int32), np.zeros(0))
        rows = []
        for e in range(self.ne):
            rows.append((-math.inf, 0.0, [self.foff + e, self.foff + self.ne + e, e],
                         [1.0, 1.0, -big]))
        out: dict[int, list[int]] = {v: [] for v in range(n)}
        inn: dict[int, list[int]] = {v: [] for v in range(n)}
        for a, (i, j) in enumerate(arcs):
            out[i].append(a)
            inn[j].append(a)
        for v in range(n):
            if v == root:
                continue
            idx = [self.foff + a for a in inn[v]] + [self.foff + a for a in out[v]]
            rows.append((0.0, 0.0, idx + [self.yoff + v],
                         [1.0] * len(inn[v]) + [-1.0] * len(out[v]) + [-1.0]))
        self.add_rows(rows)

    # ------------------------------------------------------------------ cuts
    def _gsec(self, s: set[int], i: int):
        key = (frozenset(s), i)
        if key in self.cut_keys:
            return None
        self.cut_keys.add(key)
        idx = [self.eidx[(min(a, b), max(a, b))] for a in s for b in range(self.n) if b not in s]
        return (0.0, math.inf, idx + [self.yoff + i], [1.0] * len(idx) + [-2.0])

    def separate(self, x: np.ndarray, y: np.ndarray, integral: bool) -> int:
        cuts = []
        n, root = self.n, self.root
        plain = [v for v in range(n) if v not in (root, self.dummy)]
        for e, (i, j) in enumerate(self.edges):  # x_ij <= y_i for nodes other than the root
            if self.open and self.dummy in (i, j):
                continue
            if root in (i, j):
                continue
            for v in (i, j):
                if x[e] > y[v] + _EPS and (("e", e, v) not in self.cut_keys):
                    self.cut_keys.add(("e", e, v))  # type: ignore[arg-type]
                    cuts.append((-math.inf, 0.0, [e, self.yoff + v], [1.0, -1.0]))
        ii = np.array([i for i, _ in self.edges])
        jj = np.array([j for _, j in self.edges])
        on = x > _EPS
        g = csr_matrix((np.ones(on.sum()), (ii[on], jj[on])), shape=(n, n))
        ncomp, label = connected_components(g, directed=False)
        found: set[int] = set()
        if ncomp > 1:
            for c in range(ncomp):
                comp = set(np.flatnonzero(label == c).tolist())
                if root in comp:
                    continue
                members = sorted(comp, key=lambda v: (-y[v], v))
                for v in members[: len(members) if integral else 3]:
                    if y[v] > _EPS:
                        cut = self._gsec(comp, v)
                        if cut:
                            cuts.append(cut)
                found |= comp
        if not cuts and not integral:
            cap = np.rint(x * _FLOW_SCALE).astype(np.int64)
            keep = cap > 0
            rr = np.concatenate([ii[keep], jj[keep]])
            cc = np.concatenate([jj[keep], ii[keep]])
            vv = np.concatenate([cap[keep], cap[keep]]).astype(np.int32)
            graph = csr_matrix((vv, (rr, cc)), shape=(n, n))
            dense = graph.toarray()
            for v in sorted(plain, key=lambda v: (-y[v], v)):
                if y[v] <= 1e-3 or v in found or label[v] != label[root]:
                    continue
                res = maximum_flow(graph, root, v, method="dinic")
                if res.flow_value >= (2 * y[v] - 1e-4) * _FLOW_SCALE:
                    continue
                resid = dense - res.flow.toarray()
                seen = np.zeros(n, bool)
                seen[root] = True
                stack = [root]
                while stack:
                    u = stack.pop()
                    for w in np.flatnonzero((resid[u] > 0) & ~seen):
                        seen[w] = True
                        stack.append(int(w))
                s = set(np.flatnonzero(~seen).tolist())
                for w in sorted(s, key=lambda w: (-y[w], w))[:3]:
                    cut = self._gsec(s, w)
                    if cut:
                        cuts.append(cut)
                found |= s
        self.add_rows(cuts)
        self.n_cuts += len(cuts)
        return len(cuts)

    # ------------------------------------------------------------------ solutions
    def split(self, col: np.ndarray):
        return col[: self.ne], col[self.yoff : self.yoff + self.n], col[self.zoff :]

    def purchase(self, visited: list[int]) -> tuple[float, np.ndarray] | None:
        """Greedy purchase at ``visited`` (:func:`~sh_opt.tpp.model.greedy_purchase`): its cost
        and its ``z`` vector, or ``None`` if some demand cannot be met there."""
        plan, unmet = greedy_purchase(self.price, self.quantity, self.demand, visited)
        if unmet:
            return None
        z = np.zeros(len(self.offers))
        for key, units in plan.items():
            z[self.offer_index[key]] = units
        return float(sum(u * float(self.price[i, k]) for (i, k), u in plan.items())), z

    def start_vector(self, route: list[int], z: np.ndarray) -> np.ndarray:
        col = np.zeros(self.h.getNumCol())
        legs = list(zip(route[:-1], route[1:], strict=True))
        if self.open:
            legs += [(route[-1], self.dummy), (self.dummy, route[0])]
        elif len(route) > 1:
            legs.append((route[-1], route[0]))
        for a, b in legs:
            col[self.eidx[(min(a, b), max(a, b))]] += 1.0
        for v in route:
            col[self.yoff + v] = 1.0
        if self.open:
            col[self.yoff + self.dummy] = 1.0
        col[self.zoff : self.zoff + len(z)] = z
        if self.foff is not None:
            seq = route + ([self.dummy] if self.open else [])
            k = len(seq) - 1
            for t, (a, b) in enumerate(zip(seq[:-1], seq[1:], strict=True)):
                e = self.eidx[(min(a, b), max(a, b))]
                col[self.foff + e + (0 if a < b else self.ne)] = k - t
        return col
