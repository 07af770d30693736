"""The TPP MILP on HiGHS: variables, rows, the separation of every cut family, MIP starts.

See :mod:`sh_opt.tpp._milp` for the solve loop and ``formulations/tpp.md`` for the maths and
the validity proof of each family. The families (``Model.separate``):

``link``
    ``x_e <= y_v`` for an edge ``e`` at ``v`` (neither end the root).
``gsec``
    ``x(delta(T)) >= 2 y_i`` for ``T`` without the root and ``i in T``: connected components
    of the support graph, and exact minimum cuts (max-flow) from the root to each ``i``.
``conn``
    ``x(delta(T)) >= 2`` for ``T`` without the root whose complement cannot supply some
    product ``k`` (``sum_{i not in T} u_ik < d_k``): max-flow from the root to a cover of ``k``.
``cover``
    ``y(C) >= 1`` for a product ``k`` and a market set ``C`` whose complement cannot supply
    ``k``; separated exactly by a knapsack dynamic programme on the LP values ``y``.
``fcover`` (off by default)
    flow covers of a capacitated product's purchase set.
``pconn`` (off by default)
    ``sum_{i in T} z_ik <= (c / 2) x(delta(T))``, ``c = min(d_k, u_k(T))``: what is bought in
    ``T`` needs a visit to ``T``; one max-flow per product.

The max-flows run in the compiled :func:`sh_opt.tpp._kernels.min_cut`.
"""

from __future__ import annotations

import math
import os
import sys
import time

import highspy
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ._kernels import min_cut

__all__ = ["Model", "new_highs", "set_time_limit"]

_FLOW_SCALE = 1_000_000  # max-flow capacities are x rounded to 1 / _FLOW_SCALE
_EPS = 1e-6
_VIOL = 1e-4  # a cut is added if violated by more than this (absolute, rows are O(1))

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


def set_time_limit(h: highspy.Highs, seconds: float) -> None:
    """Let the next ``h.run()`` take at most ``seconds`` more.

    HiGHS compares its ``time_limit`` option with the object's *cumulative* run time
    (``getRunTime``: every earlier ``run`` of the same object counts), not with the time of
    the run at hand; a bare ``time_limit = seconds left`` would stop a later run early by
    all the time the earlier runs took.
    """
    limit = h.getRunTime() + min(max(seconds, 1e-3), 1e7)
    h.setOptionValue("time_limit", float(limit))


Row = tuple[float, float, np.ndarray, np.ndarray]


class Model:
    """One TPP as a HiGHS model (open paths through a dummy node), with its cut pool.

    Columns: ``x_e`` for the edges ``i < j`` (``0 .. ne-1``), ``y_v`` (``yoff + v``), ``z``
    for the offers (``zoff + t``), and optionally the flow arcs (``foff ..``).
    """

    def __init__(self, d, root, price, quantity, demand, open_path):
        d = np.asarray(d, dtype=float)
        quantity = np.asarray(quantity)
        demand = np.asarray(demand)
        n = len(d)
        self.n_real, self.root, self.open = n, root, open_path
        self.dummy = n if open_path else None
        self.n = nn = n + 1 if open_path else n
        dd = np.zeros((nn, nn))
        dd[:n, :n] = d
        self.d = dd
        iu, ju = np.triu_indices(nn, 1)
        self.ei, self.ej = iu.astype(np.int64), ju.astype(np.int64)
        self.edges = list(zip(iu.tolist(), ju.tolist(), strict=True))
        self.ne = ne = len(iu)
        self.eid = np.full((nn, nn), -1, dtype=np.int64)
        self.eid[iu, ju] = np.arange(ne)
        self.eid[ju, iu] = np.arange(ne)
        self.yoff = ne
        oi, ok = np.nonzero((quantity > 0) & (demand[None, :] > 0))
        self.oi, self.ok = oi.astype(np.int64), ok.astype(np.int64)
        self.offers = list(zip(oi.tolist(), ok.tolist(), strict=True))
        self.zoff = ne + nn
        self.price, self.quantity, self.demand = price, quantity, demand
        u = (np.minimum(quantity, demand[None, :]) * (quantity > 0)).astype(float)
        self.u = u
        self.products = np.flatnonzero(demand > 0)
        self.h = h = new_highs()
        h.setOptionValue("output_flag", False)
        h.setOptionValue("random_seed", 0)
        h.setOptionValue("threads", 1)
        cost = np.concatenate([dd[iu, ju], np.zeros(nn), np.asarray(price, float)[oi, ok]])
        lb = np.zeros(len(cost))
        ub = np.ones(len(cost))
        at_root = (iu == root) | (ju == root)
        if open_path:
            e_rt = self.eid[root, self.dummy]
            lb[e_rt], ub[e_rt] = 1.0, 2.0
        else:
            ub[:ne][at_root] = 2.0
        lb[self.yoff + root] = 1.0
        total = u.sum(axis=0)
        short = total[None, :] - u < demand[None, :]  # i is the only way to meet k
        self.forced = np.flatnonzero((short & (u > 0)).any(axis=1))
        lb[self.yoff + self.forced] = 1.0
        if open_path:
            lb[self.yoff + self.dummy] = 1.0
        ub[self.zoff :] = u[oi, ok]
        self.col_lb, self.col_ub = lb, ub
        h.addCols(len(cost), cost, lb, ub, 0, np.zeros(1, np.int32), np.zeros(0, np.int32),
                  np.zeros(0))
        # degree rows: x(delta(v)) - 2 y_v = 0
        rows_v = np.concatenate([iu, ju, np.arange(nn)])
        cols_v = np.concatenate([np.arange(ne), np.arange(ne), self.yoff + np.arange(nn)])
        vals_v = np.concatenate([np.ones(2 * ne), np.full(nn, -2.0)])
        self._add_matrix(np.zeros(nn), np.zeros(nn), rows_v, cols_v, vals_v, nn)
        # buy only where visited: z_t - u_t y_i <= 0
        no = len(oi)
        t = np.arange(no)
        self._add_matrix(np.full(no, -math.inf), np.zeros(no), np.concatenate([t, t]),
                         np.concatenate([self.zoff + t, self.yoff + oi]),
                         np.concatenate([np.ones(no), -u[oi, ok]]), no)
        # demand: sum_t z_t = d_k; product k's row index = position in self.products
        pos = np.full(len(demand), -1)
        pos[self.products] = np.arange(len(self.products))
        dk = demand[self.products].astype(float)
        self._add_matrix(dk, dk, pos[ok], self.zoff + t, np.ones(no), len(self.products))
        # knapsack rows sum_i u_ik y_i >= d_k for the capacitated products (implied by the
        # LP; written out so that HiGHS's own cover separator sees them)
        self.capacitated = [k for k in self.products
                            if np.any((u[:, k] > 0) & (u[:, k] < demand[k]))]
        rows = []
        for k in self.capacitated:
            idx = np.flatnonzero(u[:, k] > 0)
            rows.append((float(demand[k]), math.inf, self.yoff + idx, u[idx, k]))
        self.add_rows(rows)
        self.n_base_rows = self.h.getNumRow()  # cut rows come after these
        self.row_keys: list = []  # the pool key of every cut row, in row order
        self._pending: list = []
        self.foff = None
        self.cut_keys: set = set()
        self.n_cuts = 0
        self.family_counts = {"link": 0, "gsec": 0, "conn": 0, "cover": 0, "fcover": 0,
                              "pconn": 0}
        # the offers of each product (flow cover and purchase connectivity separation)
        self.offers_of = {k: np.flatnonzero(self.ok == k) for k in self.products.tolist()}
        self.families: tuple[str, ...] = ("link", "gsec", "conn", "cover")
        self.record: list[tuple[str, Row]] | None = None
        self.sparse_rows = os.environ.get("SH_OPT_TPP_SPARSE", "1") == "1"

    # ------------------------------------------------------------------ rows
    def _add_matrix(self, lo, hi, r, c, v, nrows) -> None:
        a = csr_matrix((v, (r, c)), shape=(nrows, self.h.getNumCol()))
        a.sort_indices()
        self.h.addRows(nrows, lo, hi, a.nnz, a.indptr[:-1].astype(np.int32),
                       a.indices.astype(np.int32), a.data)

    def add_rows(self, rows: list[Row]) -> None:
        """Add rows ``(lower, upper, column indices, values)``."""
        if not rows:
            return
        lo = np.array([r[0] for r in rows], dtype=float)
        hi = np.array([r[1] for r in rows], dtype=float)
        starts = np.cumsum([0] + [len(r[2]) for r in rows[:-1]]).astype(np.int32)
        idx = np.concatenate([np.asarray(r[2], np.int32) for r in rows])
        val = np.concatenate([np.asarray(r[3], float) for r in rows])
        self.h.addRows(len(rows), lo, hi, len(idx), starts, idx, val)

    def _new_key(self, key) -> None:
        self.cut_keys.add(key)
        self._pending.append(key)

    def purge_slack(self, min_slack: float = 1e-3) -> int:
        """Delete the cut rows that are slack (by more than ``min_slack``) and have a zero
        dual at the current LP solution; their keys leave the pool, so a deleted cut can be
        separated again. Returns how many rows were deleted (the basis stays valid: a
        slack row is basic)."""
        if self.foff is not None or not self.row_keys:
            return 0
        sol = self.h.getSolution()
        lp = self.h.getLp()
        base = self.n_base_rows
        act = np.asarray(sol.row_value)[base:]
        lo = np.asarray(lp.row_lower_)[base:]
        hi = np.asarray(lp.row_upper_)[base:]
        dual = np.asarray(sol.row_dual)[base:] if sol.dual_valid else np.zeros(len(act))
        slack = np.minimum(act - lo, hi - act)
        drop = np.flatnonzero((slack > min_slack) & (np.abs(dual) < 1e-9))
        if len(drop) == 0:
            return 0
        self.h.deleteRows(len(drop), (base + drop).astype(np.int32))
        gone = set(drop.tolist())
        for i in drop.tolist():
            self.cut_keys.discard(self.row_keys[i])
        self.row_keys = [k for i, k in enumerate(self.row_keys) if i not in gone]
        return int(len(drop))

    def _link_row(self, e: int, end: int) -> Row:
        """``x_e - y_end <= 0``."""
        return (-math.inf, 0.0, np.array([e, self.yoff + end]), np.array([1.0, -1.0]))

    def row_of(self, key) -> Row:
        """The cut row of a pool key, rebuilt by the builder the separation uses (on the
        current fixings): a purged cut wanted back, or a cut from another process's pool
        (the keys are the same in every process: node, offer and market masks)."""
        kind = key[0]
        if kind == "e":
            return self._link_row(int(key[1]), int(key[2]))
        if kind == "g":
            return self._gsec_row(np.frombuffer(key[1], bool), int(key[2]))
        if kind == "c":
            return self._conn_row(np.frombuffer(key[1], bool))
        if kind == "v":
            return self._cover_row(np.frombuffer(key[1], bool))
        if kind == "p":
            return self._pconn_row(int(key[1]), np.frombuffer(key[2], bool))
        if kind == "f":
            return self._fcover_row(int(key[1]), np.frombuffer(key[2], bool))
        raise ValueError(f"not a cut pool key: {key!r}")

    def add_pool_rows(self, keys: list) -> int:
        """Add the cut rows of ``keys`` that are not in the pool (rebuilt by
        :meth:`row_of`), after the current rows; returns how many were added."""
        new = [k for k in dict.fromkeys(keys) if k not in self.cut_keys]
        if not new:
            return 0
        self.add_rows([self.row_of(k) for k in new])
        self.cut_keys.update(new)
        self.row_keys.extend(new)
        return len(new)

    def add_flow(self) -> None:
        """Single-commodity flow rows: make every integer point one tour (no re-solves).

        Arcs only on the edges not fixed at 0 (reduced-cost fixing happens before, and a
        fixed edge carries no flow anyway): ``f_ij + f_ji <= (n-1) x_e`` and, at every node
        but the root, inflow - outflow ``= y_v``.
        """
        n, root = self.n, self.root
        self.foff = self.h.getNumCol()
        live = np.flatnonzero(self.col_ub[: self.ne] > 0)
        nl = len(live)
        self.flow_pos = np.full(self.ne, -1, dtype=np.int64)
        self.flow_pos[live] = np.arange(nl)
        self.n_flow_edges = nl
        big = float(n - 1)
        self.h.addCols(2 * nl, np.zeros(2 * nl), np.zeros(2 * nl), np.full(2 * nl, big), 0,
                       np.zeros(1, np.int32), np.zeros(0, np.int32), np.zeros(0))
        t = np.arange(nl)
        self._add_matrix(np.full(nl, -math.inf), np.zeros(nl), np.concatenate([t, t, t]),
                         np.concatenate([self.foff + t, self.foff + nl + t, live]),
                         np.concatenate([np.ones(2 * nl), np.full(nl, -big)]), nl)
        # arc a = (tail, head): forward arcs ei -> ej, then backward ej -> ei
        tail = np.concatenate([self.ei[live], self.ej[live]])
        head = np.concatenate([self.ej[live], self.ei[live]])
        arcs = self.foff + np.arange(2 * nl)
        keep_in, keep_out = head != root, tail != root
        row_of = np.full(n, -1, dtype=np.int64)
        others = np.array([v for v in range(n) if v != root], dtype=np.int64)
        row_of[others] = np.arange(len(others))
        rows = np.concatenate([row_of[head[keep_in]], row_of[tail[keep_out]], row_of[others]])
        cols = np.concatenate([arcs[keep_in], arcs[keep_out], self.yoff + others])
        vals = np.concatenate([np.ones(int(keep_in.sum())), -np.ones(int(keep_out.sum())),
                               -np.ones(len(others))])
        zero = np.zeros(len(others))
        self._add_matrix(zero, zero, rows, cols, vals, len(others))

    # ------------------------------------------------------------------ cut rows
    def delta(self, t_mask: np.ndarray) -> np.ndarray:
        """Edge indices of ``delta(T)`` for a node mask ``T``, without the edges fixed at 0
        (by reduced cost: no solution below the incumbent uses them, see ``_milp``)."""
        return np.flatnonzero((t_mask[self.ei] != t_mask[self.ej]) & (self.col_ub[: self.ne] > 0))

    def cut_terms(self, t_mask: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """``x(delta(T))`` as ``(columns, values)``, in the sparsest of three forms that are
        equal on every point satisfying the degree rows ``x(delta(v)) = 2 y_v``:
        ``x(delta(T))``, ``2 y(T) - 2 x(E(T))`` and ``2 y(S) - 2 x(E(S))`` with
        ``S = V \\ T`` (``formulations/tpp.md``, "Sparse cut rows"). Edges fixed at 0 are
        left out. With ``sparse_rows`` off, always the first form."""
        live = self.col_ub[: self.ne] > 0
        a, b = t_mask[self.ei], t_mask[self.ej]
        cross = np.flatnonzero((a != b) & live)
        if not self.sparse_rows:
            return cross, np.ones(len(cross))
        inner = np.flatnonzero(a & b & live)
        outer = np.flatnonzero(~a & ~b & live)
        nt = int(t_mask.sum())
        sizes = (len(cross), len(inner) + nt, len(outer) + self.n - nt)
        best = int(np.argmin(sizes))
        if best == 0 or sizes[best] >= sizes[0]:
            return cross, np.ones(len(cross))
        side = t_mask if best == 1 else ~t_mask
        edges = inner if best == 1 else outer
        ys = self.yoff + np.flatnonzero(side)
        return (np.concatenate([edges, ys]),
                np.concatenate([np.full(len(edges), -2.0), np.full(len(ys), 2.0)]))

    def gsec_row(self, t_mask: np.ndarray, i: int) -> Row | None:
        """``x(delta(T)) - 2 y_i >= 0`` (``None`` if already in the pool)."""
        key = ("g", t_mask.tobytes(), int(i))
        if key in self.cut_keys:
            return None
        self._new_key(key)
        return self._gsec_row(t_mask, int(i))

    def _gsec_row(self, t_mask: np.ndarray, i: int) -> Row:
        cols, vals = self.cut_terms(t_mask)
        return (0.0, math.inf, *_merge(np.append(cols, self.yoff + i), np.append(vals, -2.0)))

    def conn_row(self, t_mask: np.ndarray) -> Row | None:
        """``x(delta(T)) >= 2`` (``None`` if already in the pool)."""
        key = ("c", t_mask.tobytes())
        if key in self.cut_keys:
            return None
        self._new_key(key)
        return self._conn_row(t_mask)

    def _conn_row(self, t_mask: np.ndarray) -> Row:
        return (2.0, math.inf, *self.cut_terms(t_mask))

    def cover_row(self, c_mask: np.ndarray) -> Row | None:
        """``y(C) >= 1`` (``None`` if already in the pool)."""
        key = ("v", c_mask.tobytes())
        if key in self.cut_keys:
            return None
        self._new_key(key)
        return self._cover_row(c_mask)

    def _cover_row(self, c_mask: np.ndarray) -> Row:
        idx = np.flatnonzero(c_mask)
        return (1.0, math.inf, self.yoff + idx, np.ones(len(idx)))

    def short_products(self, s_mask: np.ndarray) -> np.ndarray:
        """Products that the markets of ``S`` (a node mask) cannot supply."""
        cap = (self.u[: self.n_real][s_mask[: self.n_real]]).sum(axis=0)
        return self.products[cap[self.products] < self.demand[self.products]]

    # ------------------------------------------------------------------ separation
    def separate(self, x: np.ndarray, y: np.ndarray, integral: bool,
                 families: tuple[str, ...] = ("link", "gsec", "conn", "cover"),
                 max_flow_nodes: int | None = None, deadline: float = math.inf,
                 z: np.ndarray | None = None) -> int:
        """Add the violated cuts of ``families`` at the point ``(x, y)``; return how many.

        ``integral``: the point is a MILP solution (every root-free component of the support
        gets cut off). Otherwise an LP point: components first, then exact max-flow
        separation of ``gsec`` (to each node) and ``conn`` (to a cover of each product),
        and the knapsack separation of ``cover``; the max-flow loops stop at ``deadline``
        (a :func:`time.perf_counter` value).
        """
        cuts: list[tuple[str, Row]] = []
        n, root = self.n, self.root
        if "link" in families and not integral:
            ok = (self.ei != root) & (self.ej != root)
            if self.open:
                ok &= (self.ei != self.dummy) & (self.ej != self.dummy)
            for end in (self.ei, self.ej):
                viol = np.flatnonzero(ok & (x > y[end] + _VIOL))
                for e in viol.tolist():
                    key = ("e", e, int(end[e]))
                    if key not in self.cut_keys:
                        self._new_key(key)
                        cuts.append(("link", self._link_row(e, int(end[e]))))
        on = x > _EPS
        g = csr_matrix((np.ones(int(on.sum())), (self.ei[on], self.ej[on])), shape=(n, n))
        ncomp, label = connected_components(g, directed=False)
        in_cut = np.zeros(n, bool)
        if ncomp > 1:
            root_side = label == label[root]
            for c in range(ncomp):
                t_mask = label == c
                if t_mask[root]:
                    continue
                members = np.flatnonzero(t_mask)
                if y[members].max() <= _VIOL:
                    continue
                order = members[np.argsort(-y[members], kind="stable")]
                for v in order[: (len(order) if integral else 3)]:
                    if y[v] > _VIOL:
                        row = self.gsec_row(t_mask, int(v))
                        if row is not None:
                            cuts.append(("gsec", row))
                in_cut |= t_mask
            # the root's component cannot supply a product: the rest must be reached
            if "conn" in families and len(self.short_products(root_side)):
                row = self.conn_row(~root_side)
                if row is not None:
                    cuts.append(("conn", row))
        if not integral:
            gsec_flow = "gsec" in families and not cuts
            fams = tuple(f for f in families if f != "gsec" or gsec_flow)
            cuts += self._separate_flow(x, y, fams, max_flow_nodes, deadline)
            if "fcover" in families and z is not None:
                cuts += self._separate_fcover(y, z)
            if "pconn" in families and z is not None:
                cuts += self._separate_pconn(x, z, deadline)
        rows = [r for _, r in cuts]
        if self.record is not None:  # tests check every cut against brute force
            self.record.extend(cuts)
        if len(self._pending) != len(rows):  # pragma: no cover - a programming error
            raise RuntimeError("cut keys and cut rows out of step")
        self.row_keys.extend(self._pending)
        self._pending = []
        self.add_rows(rows)
        for fam, _ in cuts:
            self.family_counts[fam] += 1
        self.n_cuts += len(rows)
        return len(rows)

    def _dense_capacity(self, x: np.ndarray) -> np.ndarray:
        """The ``(n + 1, n + 1)`` capacity matrix of the support graph of ``x`` (each edge
        both ways), with an empty column ``n`` for a super-sink."""
        cap = np.zeros((self.n + 1, self.n + 1))
        # rounded to 1e-6, as the integer max-flows before the kernel had them: LP noise
        # below 5e-7 is no arc (each cut found is checked on the exact x before it is kept)
        xx = np.rint(np.maximum(x, 0.0) * _FLOW_SCALE) / _FLOW_SCALE
        cap[self.ei, self.ej] = xx
        cap[self.ej, self.ei] = xx
        return cap

    def _separate_flow(self, x, y, families, max_flow_nodes,
                       deadline: float) -> list[tuple[str, Row]]:
        cuts: list[tuple[str, Row]] = []
        n, root = self.n, self.root
        if "conn" in families or "cover" in families:
            cap = None
            seen: set[bytes] = set()
            # every cover of a product that the markets at y = 1 can supply alone contains
            # one of them: y(C) >= 1, and x(delta(T)) >= 2 y_i = 2 through gsec; skip it
            sure = y[: self.n_real] >= 1.0 - _EPS
            supply = self.u[: self.n_real][sure].sum(axis=0)
            todo = self.products[supply[self.products] < self.demand[self.products]]
            for k in todo.tolist():
                if time.perf_counter() > deadline:
                    return cuts
                cmask = self._min_cover(k, y)
                if cmask is None:
                    continue
                ysum = y[: self.n_real][cmask]
                if "cover" in families and ysum.sum() < 1.0 - _VIOL:
                    full = np.zeros(n, bool)
                    full[: self.n_real] = cmask
                    row = self.cover_row(full)
                    if row is not None:
                        cuts.append(("cover", row))
                if "conn" not in families:
                    continue
                # a node i of C_k with y_i = 1 already forces x(delta(T)) >= 2 y_i = 2 for
                # every T containing it through the gsec rows (separated in the same round):
                # such a product cannot give a violated conn cut that gsec does not
                if "gsec" in families and ysum.max() >= 1.0 - _EPS:
                    continue
                key = cmask.tobytes()
                if key in seen:  # the same sink set as an earlier product: the same cut
                    continue
                seen.add(key)
                if cap is None:  # one matrix for every product: only the sink arcs change
                    cap = self._dense_capacity(x)
                cap[:, n] = 0.0
                cap[: self.n_real, n][cmask] = 4.0
                flow, side = min_cut(cap, root, n, stop_at=2.0 - _VIOL)
                if flow >= 2.0 - _VIOL or side[root]:
                    continue
                t_mask = side[:n]
                if x[self.delta(t_mask)].sum() >= 2.0 - _VIOL:  # pragma: no cover - rounding
                    continue
                row = self.conn_row(t_mask)
                if row is not None:
                    cuts.append(("conn", row))
        if "gsec" in families:
            cap0 = self._dense_capacity(x)[:n, :n].copy()
            covered = np.zeros(n, bool)
            cand = [v for v in np.argsort(-y, kind="stable").tolist()
                    if v not in (root, self.dummy) and y[v] > 1e-3]
            if max_flow_nodes is not None:
                cand = cand[:max_flow_nodes]
            for v in cand:
                if covered[v]:
                    continue
                if time.perf_counter() > deadline:
                    break
                flow, t_mask = min_cut(cap0, root, v, stop_at=2 * y[v] - _VIOL)
                if flow >= 2 * y[v] - _VIOL or t_mask[root]:
                    continue
                members = np.flatnonzero(t_mask)
                for w in members[np.argsort(-y[members], kind="stable")][:2].tolist():
                    if 2 * y[w] > x[self.delta(t_mask)].sum() + _VIOL:
                        row = self.gsec_row(t_mask, w)
                        if row is not None:
                            cuts.append(("gsec", row))
                covered |= t_mask
        return cuts

    def _separate_pconn(self, x: np.ndarray, z: np.ndarray,
                        deadline: float) -> list[tuple[str, Row]]:
        """Purchase connectivity cuts ``sum_{i in T} z_ik <= (c / 2) x(delta(T))``,
        ``c = min(d_k, sum_{i in T} u_ik)``, for ``T`` without the root
        (``formulations/tpp.md``): what is bought in ``T`` needs a visit to ``T``.

        Separated exactly (for ``c = d_k``) per product by one maximum flow from the root to a
        super-sink fed by every market ``i`` of ``k`` with capacity ``2 z_ik / d_k``: a flow
        below 2 leaves a minimum cut ``T`` with ``(2 / d_k) z_k(T) > x(delta(T))``; the row
        is written with ``c``, which only tightens it."""
        cuts: list[tuple[str, Row]] = []
        n, root = self.n, self.root
        cap = None
        for k in self.products.tolist():
            if time.perf_counter() > deadline:
                break
            offs = self.offers_of[k]
            zz = z[offs]
            dk = float(self.demand[k])
            mk = self.oi[offs]
            live = zz > _EPS * dk
            if not live.any():
                continue
            if cap is None:
                cap = self._dense_capacity(x)
            cap[:, n] = 0.0
            cap[mk[live], n] = 2.0 * zz[live] / dk
            flow, side = min_cut(cap, root, n, stop_at=2.0 - _VIOL)
            if flow >= 2.0 - _VIOL or side[root]:
                continue
            t_mask = side[:n]
            inside = t_mask[mk]
            c = min(dk, float(self.u[mk[inside], k].sum()))
            if c <= 0:
                continue
            edges = self.delta(t_mask)
            if (2.0 / c) * float(zz[inside].sum()) <= float(x[edges].sum()) + _VIOL:
                continue
            key = ("p", int(k), t_mask.tobytes())
            if key in self.cut_keys:
                continue
            self._new_key(key)
            cuts.append(("pconn", self._pconn_row(int(k), t_mask)))
        return cuts

    def _pconn_row(self, k: int, t_mask: np.ndarray) -> Row:
        """``(2 / c) z_k(T) - x(delta(T)) <= 0`` (:meth:`_separate_pconn`)."""
        offs = self.offers_of[k]
        mk = self.oi[offs]
        inside = t_mask[mk]
        c = min(float(self.demand[k]), float(self.u[mk[inside], k].sum()))
        ecols, evals = self.cut_terms(t_mask)
        cols = np.concatenate([self.zoff + offs[inside], ecols])
        vals = np.concatenate([np.full(int(inside.sum()), 2.0 / c), -evals])
        return (-math.inf, 0.0, cols, vals)

    def _separate_fcover(self, y: np.ndarray, z: np.ndarray) -> list[tuple[str, Row]]:
        """Flow cover cuts of each capacitated product's purchase set
        ``{sum_i z_ik = d_k, 0 <= z_ik <= u_ik y_i}``: for a market set ``C`` with
        ``lam = u(C) - d_k > 0``, ``sum_C z_ik + sum_C (u_ik - lam)^+ (1 - y_i) <= d_k``
        (``formulations/tpp.md``). Candidates: the least ``sum_C (1 - y_i)`` with
        ``u(C) >= d_k + 1`` (knapsack DP), and the markets by decreasing ``z`` until
        ``u(C) > d_k``."""
        cuts: list[tuple[str, Row]] = []
        for k in self.capacitated:
            offs = self.offers_of[k]
            dk = float(self.demand[k])
            mk = self.oi[offs]
            u = self.u[mk, k]
            yy = np.clip(y[mk], 0.0, 1.0)
            zz = z[offs]
            cands = []
            c1 = _knapsack_min(1.0 - yy, u.astype(np.int64), int(dk) + 1)
            if c1 is not None:
                cands.append(c1)
            order = np.lexsort((-yy, -zz))
            cum = np.cumsum(u[order])
            stop = int(np.searchsorted(cum, dk, side="right"))
            if stop < len(order):
                c2 = np.zeros(len(u), bool)
                c2[order[: stop + 1]] = True
                cands.append(c2)
            for cm in cands:
                lam = float(u[cm].sum()) - dk
                if lam <= _EPS:
                    continue
                coef = np.maximum(u[cm] - lam, 0.0)
                lhs = float(zz[cm].sum() + (coef * (1.0 - yy[cm])).sum())
                if lhs <= dk + _VIOL * max(1.0, dk):
                    continue
                key = ("f", int(k), cm.tobytes())
                if key in self.cut_keys:
                    continue
                self._new_key(key)
                cuts.append(("fcover", self._fcover_row(int(k), cm)))
        return cuts

    def _fcover_row(self, k: int, cm: np.ndarray) -> Row:
        """``z_k(C) + sum_C (u_ik - lam)^+ (1 - y_i) <= d_k`` (:meth:`_separate_fcover`)."""
        offs = self.offers_of[k]
        dk = float(self.demand[k])
        mk = self.oi[offs]
        u = self.u[mk, k]
        lam = float(u[cm].sum()) - dk
        coef = np.maximum(u[cm] - lam, 0.0)
        keep = coef > 0
        cols = np.concatenate([self.zoff + offs[cm], self.yoff + mk[cm][keep]])
        vals = np.concatenate([np.ones(int(cm.sum())), -coef[keep]])
        return (-math.inf, dk - float(coef.sum()), cols, vals)

    def _min_cover(self, k: int, y: np.ndarray) -> np.ndarray | None:
        """The market set ``C`` of least ``y(C)`` whose complement cannot supply ``k``.

        ``C`` must hold capacity ``>= U_k - d_k + 1`` (``U_k = sum_i u_ik``): a 0-1 knapsack
        with integer weights, solved exactly by dynamic programming over the capacity.
        Returns a mask over the real nodes (``None`` if ``k`` has no offer).
        """
        col = self.u[:, k]
        idx = np.flatnonzero(col > 0)
        if len(idx) == 0:
            return None
        w = col[idx].astype(np.int64)
        need = int(w.sum() - int(self.demand[k]) + 1)
        mask = np.zeros(self.n_real, bool)
        if np.all(w >= int(self.demand[k])):  # uncapacitated product: every market of k
            mask[idx] = True
            return mask
        yy = np.clip(y[idx], 0.0, 1.0)
        m = len(idx)
        table = np.full((m + 1, need + 1), math.inf)  # table[t, c]: least y, first t items,
        table[0, 0] = 0.0  # capacity min(sum, need) == c
        for t in range(m):
            prev, wt = table[t], int(w[t])
            cur = prev.copy()
            if wt < need:
                cur[wt:need] = np.minimum(cur[wt:need], prev[: need - wt] + yy[t])
            lo = max(0, need - wt)
            cur[need] = min(cur[need], float(prev[lo:].min()) + yy[t])
            table[t + 1] = cur
        if not math.isfinite(table[m, need]):
            return None
        c = need
        for t in range(m - 1, -1, -1):  # backtrack
            if c == 0:
                break
            if table[t + 1, c] == table[t, c]:
                continue
            mask[idx[t]] = True
            wt = int(w[t])
            if c < need:
                c -= wt
            else:
                lo = max(0, need - wt)
                c = lo + int(np.argmin(table[t, lo:]))
        return mask

    # ------------------------------------------------------------------ solutions
    def split(self, col: np.ndarray):
        return col[: self.ne], col[self.yoff : self.yoff + self.n], col[self.zoff :]

    def start_vector(self, route: list[int], plan: np.ndarray) -> np.ndarray:
        """The full column vector of a tour and its purchase plan (``(n, K)`` units)."""
        col = np.zeros(self.h.getNumCol())
        legs = list(zip(route[:-1], route[1:], strict=True))
        if self.open:
            legs += [(route[-1], self.dummy), (self.dummy, route[0])]
        elif len(route) > 1:
            legs.append((route[-1], route[0]))
        for a, b in legs:
            col[self.eid[a, b]] += 1.0
        col[self.yoff + np.asarray(route)] = 1.0
        if self.open:
            col[self.yoff + self.dummy] = 1.0
        col[self.zoff : self.zoff + len(self.oi)] = plan[self.oi, self.ok]
        if self.foff is not None:
            seq = route + ([self.dummy] if self.open else [])
            k = len(seq) - 1
            for t, (a, b) in enumerate(zip(seq[:-1], seq[1:], strict=True)):
                pos = int(self.flow_pos[self.eid[a, b]])
                if pos >= 0:  # an edge fixed at 0 carries no flow (nor the tour)
                    col[self.foff + pos + (0 if a < b else self.n_flow_edges)] = k - t
        return col


def _merge(cols: np.ndarray, vals: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """One coefficient per column (summed), zeros dropped."""
    uniq, inv = np.unique(cols, return_inverse=True)
    out = np.zeros(len(uniq))
    np.add.at(out, inv, vals)
    keep = out != 0.0
    return uniq[keep], out[keep]


def _knapsack_min(cost: np.ndarray, weight: np.ndarray, need: int) -> np.ndarray | None:
    """The 0-1 set of least total ``cost`` (``>= 0``) whose integer ``weight`` sums to at
    least ``need`` (dynamic programme over the capacity, capped at ``need``); ``None`` if
    even every item together is too light."""
    m = len(cost)
    if need <= 0:
        return np.zeros(m, bool)
    if int(weight.sum()) < need:
        return None
    table = np.full((m + 1, need + 1), math.inf)
    table[0, 0] = 0.0
    for t in range(m):
        prev, wt = table[t], int(weight[t])
        cur = prev.copy()
        if wt < need:
            cur[wt:need] = np.minimum(cur[wt:need], prev[: need - wt] + cost[t])
        lo = max(0, need - wt)
        cur[need] = min(cur[need], float(prev[lo:].min()) + cost[t])
        table[t + 1] = cur
    mask = np.zeros(m, bool)
    c = need
    for t in range(m - 1, -1, -1):
        if c == 0:
            break
        if table[t + 1, c] == table[t, c]:
            continue
        mask[t] = True
        wt = int(weight[t])
        if c < need:
            c -= wt
        else:
            lo = max(0, need - wt)
            c = lo + int(np.argmin(table[t, lo:]))
    return mask
