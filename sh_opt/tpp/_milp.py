"""Branch-and-cut for the TPP on HiGHS: the MILP, its cut separation and the solve loop.

Variables (symmetric formulation of Laporte, Riera-Ledesma and Salazar-Gonzalez, 2003):
``x_e`` edge use (``{0,1}``; ``{0,1,2}`` on edges at the root, for two-node tours), ``y_i``
node visited (``y_root = 1``), ``z_ik >= 0`` units of product ``k`` bought at ``i``.
An open path is a closed tour through a dummy node joined to every node at cost 0 whose edge
to the root is forced. Subtour cuts ``x(delta(S)) >= 2 y_i`` (``root not in S``, ``i in S``)
are separated lazily: on LP points at the root (connected components, then exact min cuts),
and on every integer point of the MILP, which is re-solved until its optimum is one tour.
See ``formulations/tpp.md``. Set ``SH_OPT_TPP_DEBUG=1`` to log the bounds of each phase on
stderr.
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass

import highspy
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components, maximum_flow

from ._tour import cycle_from_edges, improve_route, route_length

__all__ = ["RawResult", "solve_arrays"]

_EPS = 1e-6
_FLOW_SCALE = 1_000_000


@dataclass
class RawResult:
    """What the solve loop returns (indices are those of the input arrays)."""

    route: list[int]
    routing_cost: float
    purchase_cost: float
    lower_bound: float
    status: str
    solve_time_s: float
    iterations: int
    cuts: int


class _Model:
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
        self.zoff = self.ne + self.n
        self.price, self.quantity, self.demand = price, quantity, demand
        self.h = h = _new_highs()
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
        z = np.zeros(len(self.offers))
        total = 0.0
        vis = set(visited)
        by_k: dict[int, list[tuple[float, int, int]]] = {}
        for t, (i, k) in enumerate(self.offers):
            if i in vis:
                by_k.setdefault(k, []).append((float(self.price[i, k]), i, t))
        for k in np.flatnonzero(self.demand > 0):
            need = float(self.demand[k])
            for pr, i, t in sorted(by_k.get(int(k), [])):
                take = min(float(self.quantity[i, k]), need)
                z[t], need, total = take, need - take, total + take * pr
                if need <= 0:
                    break
            if need > 1e-9:
                return None
        return total, z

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


def solve_arrays(d, root, price, quantity, demand, *, open_path, time_limit=None,
                 integral=False, connectivity="auto", max_root_rounds=200) -> RawResult:
    """Solve one TPP given as arrays (see :func:`sh_opt.tpp.solve` for the meaning).

    ``connectivity``: ``"flow"`` adds single-commodity flow rows before branching, so that
    every integer point is one tour and one MILP solve suffices; ``"cuts"`` relies on the
    subtour cuts alone and re-solves the MILP after cutting off each integer subtour point;
    ``"auto"`` starts as ``cuts`` and adds the flow rows after the first subtour point (at
    most two solves). All are exact; ``benchmarks/bench_tpp.py`` measures them.
    """
    if connectivity not in ("auto", "flow", "cuts"):
        raise ValueError(
            f"connectivity={connectivity!r} not understood; expected auto, flow or cuts"
        )
    t0 = time.perf_counter()
    deadline = t0 + (time_limit if time_limit is not None else math.inf)
    if not np.any(demand > 0):
        return RawResult([root], 0.0, 0.0, 0.0, "OPTIMAL", time.perf_counter() - t0, 0, 0)
    m = _Model(np.asarray(d, float), root, price, quantity, demand, open_path)
    h = m.h
    closed = not open_path
    best: tuple[float, list[int], float, float] | None = None

    def consider(visited: list[int]):
        nonlocal best
        got = m.purchase(visited)
        if got is None:
            return
        route = improve_route([root] + [v for v in visited if v != root], m.d, closed)
        rc = route_length(route, m.d, closed)
        route, rc, pc, z = _drop_nodes(m, route, rc, got[0], got[1], closed)
        if best is None or rc + pc < best[0] - 1e-9:
            best = (rc + pc, route, rc, pc, z)

    def push_start():
        if best is not None:
            col = m.start_vector(best[1], best[4])
            h.setSolution(len(col), np.arange(len(col), dtype=np.int32), col)

    consider([v for v in range(m.n_real)])  # every market: feasible by construction
    y_lp = None
    lb, stall, last = -math.inf, 0, -math.inf
    for _ in range(max_root_rounds):  # root LP cut loop
        if time.perf_counter() > deadline:
            break
        h.run()
        col = np.asarray(h.getSolution().col_value)
        obj = h.getInfo().objective_function_value
        lb = max(lb, obj)
        x, y, _ = m.split(col)
        y_lp = y
        if m.separate(x, y, integral=False) == 0:
            break
        stall = stall + 1 if obj < last + 1e-7 * max(1.0, abs(obj)) else 0
        last = obj
        if stall >= 8:
            break
    _log(f"root: lb={lb:.3f} cuts={m.n_cuts} t={time.perf_counter() - t0:.2f} "
         f"incumbent={best[0] if best else None}")
    if y_lp is not None:  # LP rounding: nodes by decreasing y until the demand is met
        ranked = sorted(range(m.n_real), key=lambda v: (-y_lp[v], v))
        chosen: list[int] = []
        for v in ranked:
            chosen.append(v)
            if y_lp[v] < 0.5 - 1e-9 and m.purchase(chosen) is not None:
                break
        consider(chosen)
    ints = np.concatenate([np.arange(m.ne), m.yoff + np.arange(m.n)]).astype(np.int32)
    h.changeColsIntegrality(len(ints), ints, np.ones(len(ints), np.uint8))
    if connectivity == "flow":
        m.add_flow()
    h.setOptionValue("mip_rel_gap", 0.0)
    h.setOptionValue("mip_abs_gap", 1.0 - 1e-6 if integral else 1e-7)
    status, iterations = "TIME_LIMIT", 0
    while True:
        remaining = deadline - time.perf_counter()
        if remaining <= 0:
            break
        h.setOptionValue("time_limit", float(min(remaining, 1e7)))
        push_start()
        h.run()
        iterations += 1
        info = h.getInfo()
        _log(f"mip {iterations}: {h.getModelStatus()} obj={info.objective_function_value:.3f} "
             f"bound={info.mip_dual_bound:.3f} nodes={info.mip_node_count} "
             f"t={time.perf_counter() - t0:.2f}")
        ms = h.getModelStatus()
        if info.mip_dual_bound > -math.inf and math.isfinite(info.mip_dual_bound):
            lb = max(lb, info.mip_dual_bound)
        if info.primal_solution_status != 2:  # no integer point at all
            if ms == highspy.HighsModelStatus.kInfeasible:
                status = "INFEASIBLE"
            break
        col = np.asarray(h.getSolution().col_value)
        x, y, _ = m.split(col)
        xr = np.rint(x).astype(int)
        visited = [v for v in range(m.n_real) if y[v] > 0.5]
        if m.separate(xr.astype(float), np.rint(y), integral=True) == 0:
            route = cycle_from_edges(root, {e: int(xr[k]) for k, e in enumerate(m.edges) if xr[k]})
            if open_path:
                route = _orient_open(route, root, m.dummy)
            rc = route_length(route, m.d, closed)
            pc = float(sum(m.price[i, k] * col[m.zoff + t] for t, (i, k) in enumerate(m.offers)))
            if best is None or rc + pc < best[0] - 1e-9:
                best = (rc + pc, route, rc, pc, np.asarray(col[m.zoff : m.zoff + len(m.offers)]))
            if ms == highspy.HighsModelStatus.kOptimal:
                status = "OPTIMAL"
                break
            if ms == highspy.HighsModelStatus.kTimeLimit:
                break
        else:
            consider(visited)
            if connectivity == "auto" and m.foff is None:
                m.add_flow()  # a subtour point: close the loop in one more solve
    if best is None:
        return RawResult([], math.nan, math.nan, lb, status, time.perf_counter() - t0,
                         iterations, m.n_cuts)
    total, route, rc, pc, _ = best
    if integral:  # integer data: the objective is an integer, so is the best bound
        total, rc, pc = float(round(total)), float(round(rc)), float(round(pc))
        lb = math.ceil(lb - 1e-6) if math.isfinite(lb) else lb
        if status == "OPTIMAL":
            lb = total
    return RawResult(route, rc, pc, float(min(lb, total)), status,
                     time.perf_counter() - t0, iterations, m.n_cuts)


def _drop_nodes(m: _Model, route, rc, pc, z, closed):
    """Greedy improvement: remove a visited node (shortcut) while the total cost decreases."""
    improved = True
    while improved and len(route) > 2:
        improved = False
        for pos in range(len(route) - 1, 0, -1):
            trial = route[:pos] + route[pos + 1 :]
            got = m.purchase(trial)
            if got is None:
                continue
            trc = route_length(trial, m.d, closed)
            if trc + got[0] < rc + pc - 1e-9:
                route, rc, pc, z, improved = trial, trc, got[0], got[1], True
                break
    return route, rc, pc, z


_quiet = False


def _new_highs() -> highspy.Highs:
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


def _log(msg: str) -> None:
    if os.environ.get("SH_OPT_TPP_DEBUG"):
        print(msg, file=sys.stderr, flush=True)


def _orient_open(full: list[int], root: int, dummy: int) -> list[int]:
    """The open path root -> ... -> end, from the cycle through the root and the dummy."""
    if len(full) > 1 and full[1] == dummy:
        return [root] + full[2:][::-1]
    return [v for v in full if v != dummy]
