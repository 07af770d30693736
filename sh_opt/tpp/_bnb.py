"""Our own branch-and-cut on the TPP LP: HiGHS solves LPs only, we branch and separate.

HiGHS 1.16 has no user-cut callback, so inside its MIP tree no cut of ours can be added;
here the tree is ours: every node is the root LP (with every cut found so far, all globally
valid) under the node's bound changes, re-solved by HiGHS's dual simplex from the basis of
the previous node (``changeColsBounds`` keeps the basis), and the families of
:meth:`sh_opt.tpp._formulation.Model.separate` are separated at every node. See
``formulations/tpp.md`` ("Our own tree") for the rules and why they are exact:

* a node is pruned when its LP bound (every row is valid for every tour, so the node LP is a
  relaxation of the node's tours) cannot beat the incumbent (by 1 on integer data);
* branching on a fractional ``y_i`` first (``y_i = 0`` / ``y_i = 1``), then on a fractional
  ``x_e`` (``x_e <= floor`` / ``x_e >= ceil``), so every point reached at a leaf is integral;
* an integral LP point at which no cut is violated is one tour (the component separation is
  exact on integral points), whose cost is its greedy purchase: it is offered to the
  incumbent and the node is closed (its LP value is the best in its subtree);
* the global lower bound is the least bound of the open nodes (the bound of their parent),
  so a time limit returns a valid bound.

Node order: depth-first dive into the child on the side of the LP value, the sibling is
queued; when a dive ends, the open node of least bound is taken next (best-bound with
dives); or, with ``dive_first=False``, always the open node of least bound. Local search
from the node's LP ``y`` at the first nodes and then every ``heur_every`` nodes, never twice
from the same rounded set (a repeat would start from the same markets, at most in another
order: a heuristic saving, the search is exact whatever it finds).
"""

from __future__ import annotations

import heapq
import math
import time
from collections.abc import Callable
from dataclasses import dataclass

import highspy
import numpy as np

from ._formulation import Model, set_time_limit

__all__ = ["TreeResult", "branch_and_cut", "prunable_bound", "tree_bound"]

_INT_TOL = 1e-6
# an LP that is infeasible, or whose dual simplex passed the cutoff (objective_bound)
_PRUNED = (highspy.HighsModelStatus.kInfeasible, highspy.HighsModelStatus.kObjectiveBound)
_SB_ITER = 400  # simplex iterations per strong-branching LP


@dataclass
class TreeResult:
    """What the tree returns: the global lower bound (original units), the node count, and
    whether it closed (every node pruned or solved)."""

    lower_bound: float
    nodes: int
    closed: bool
    max_depth: int = 0
    lp_iterations: int = 0  # dual simplex iterations of every node LP
    warm_starts: int = 0  # jumps that re-solved from the parent's stored basis


def branch_and_cut(m: Model, h: highspy.Highs, *, incumbent: Callable[[], float],
                   offer: Callable[[np.ndarray, np.ndarray], None],
                   search_from: Callable[[list[int]], None],
                   to_bound: Callable[[float], float], root_lb: float, integral: bool,
                   scale: float, deadline: float, max_rounds: int = 1,
                   heur_every: int = 10, heur_first: int = 3, strong: int = 0,
                   purge_every: int = 10, dive_first: bool = True,
                   parent_basis: bool = False,
                   log: Callable[[str], None] | None = None) -> TreeResult:
    """Branch-and-cut on the LP already in ``h`` (the root relaxation with its cuts).

    Parameters
    ----------
    m, h : Model, highspy.Highs
        The model and its HiGHS object (continuous columns; the global bounds are
        ``m.col_lb``/``m.col_ub``, reduced-cost fixings included).
    incumbent : callable
        The current incumbent cost (original units; ``inf`` if none).
    offer : callable
        Called with the rounded ``(x, y)`` of an integral one-tour LP point (the caller
        rebuilds the route and offers it to the incumbent).
    search_from : callable
        Local search from a list of visited nodes (by decreasing LP ``y``).
    to_bound : callable
        HiGHS objective (scaled units) to a valid bound in the original units.
    root_lb : float
        The bound before the tree (the root LP).
    integral, scale : bool, float
        Integer data (prune at ``UB - 1``); the cost scale of the HiGHS model.
    deadline : float
        :func:`time.perf_counter` time at which the tree stops (bound: the open nodes').
    max_rounds : int
        Separation rounds per node before the final re-solve (the cut loop stops earlier
        if nothing is violated or the bound stalls). One by default: measured faster than
        3 or 8 (``formulations/tpp.md``); a cut found after the last round is in the LP of
        every later node anyway.
    heur_every : int
        Local search from the LP ``y`` every this many nodes and at the first
        ``heur_first``.
    dive_first : bool
        Dive into a child after each branching (the sibling is queued), the open node of
        least bound when a dive ends; ``False``: always the open node of least bound (best
        bound first; the hard-gap rule of :mod:`._milp`, measured in ``formulations/tpp.md``).
    purge_every : int
        Delete the slack cut rows (:meth:`Model.purge_slack`) at node 1 and then every
        this many nodes (0: never).
    strong : int
        Strong branching on at most this many candidates whose pseudocosts are not yet
        known (reliability branching; 0: pseudocosts only).
    parent_basis : bool
        Store the final basis of each branched node with its children; a node taken from
        the queue (not the child a dive goes on with, whose parent's basis is in HiGHS
        already) is re-solved from it (:func:`_restore_basis`: its tight cut rows purged
        since are put back, rows added since are basic, slack rows deleted since are
        dropped) instead of from the basis of the node solved last.

    Returns
    -------
    TreeResult
    """
    tree = _Tree(m, h, incumbent=incumbent, offer=offer, search_from=search_from,
                 to_bound=to_bound, integral=integral, scale=scale, deadline=deadline,
                 max_rounds=max_rounds, heur_every=heur_every, heur_first=heur_first,
                 strong=strong, purge_every=purge_every, parent_basis=parent_basis, log=log)
    heap: list[tuple] = []  # (bound, -depth, id, changes, how, saved basis)
    counter = 0
    heapq.heappush(heap, (root_lb, 0, counter, {}, None, None))
    dive: tuple | None = None
    while heap or dive is not None:
        if time.perf_counter() > deadline:
            break
        if dive is not None:
            parent_lb, depth, changes, how = dive
            dive, saved = None, None  # HiGHS holds the parent's basis already
        else:
            parent_lb, negd, _, changes, how, saved = heapq.heappop(heap)
            depth = -negd
            if tree.prunable(parent_lb):
                continue
        out = tree.process(parent_lb, depth, changes, how, saved)
        if out.kind == "open":  # out of time: the node stays open
            heapq.heappush(heap, (parent_lb, -depth, counter, changes, None, None))
            counter += 1
            break
        if out.kind == "again":  # integral with a subtour (tolerances): solve it again
            dive = (out.bound, depth, changes, None)
            continue
        if out.kind == "done":
            continue
        (first, how1), (second, how2) = out.kids
        heapq.heappush(heap, (out.bound, -(depth + 1), counter, second, how2, out.basis))
        counter += 1
        if dive_first:
            dive = (out.bound, depth + 1, first, how1)
        else:
            heapq.heappush(heap, (out.bound, -(depth + 1), counter, first, how1, out.basis))
            counter += 1
        if log is not None and tree.nodes % 50 == 0:
            lo_open = min([b for b, *_ in heap], default=out.bound)
            log(f"  tree: nodes={tree.nodes} open={len(heap)} depth={depth} "
                f"node_lb={out.bound:.2f} global_lb={lo_open:.2f} ub={incumbent():.1f}")
    if dive is not None:
        heapq.heappush(heap, (dive[0], -dive[1], counter, dive[2], None, None))
    tree.finish()
    open_lbs = [b for b, *_ in heap if not tree.prunable(b)]
    return tree.result(open_lbs, root_lb)


def prunable_bound(b: float, ub: float, integral: bool) -> bool:
    """A node of bound ``b`` cannot beat the incumbent ``ub`` (by 1 on integer data)."""
    if not math.isfinite(ub):
        return False
    if integral:
        return math.ceil(b - 1e-6) >= ub - 1e-9
    return b >= ub - 1e-9 * max(1.0, abs(ub))


def tree_bound(open_lbs: list[float], ub: float, root_lb: float) -> tuple[float, bool]:
    """The global lower bound and whether the tree closed, given the bounds of the nodes
    still open (none: closed, the bound is the incumbent ``ub``)."""
    if not open_lbs:
        return float(ub), True
    return float(max(min(min(open_lbs), ub), root_lb)), False


@dataclass
class _Outcome:
    """What processing one node gives: ``kind`` is ``"open"`` (out of time, the node stays
    open), ``"done"`` (pruned, infeasible, or an integral tour), ``"again"`` (an integral
    point with a subtour: cut off, the node must be solved again) or ``"branch"`` (``kids``:
    the two children's bound changes and branching records, the one to explore first
    first; ``basis``: the node's final basis, if stored)."""

    kind: str
    bound: float = -math.inf
    kids: list | None = None
    basis: tuple | None = None


class _Tree:
    """The node processing of :func:`branch_and_cut` (one HiGHS object, one cut pool): the
    node's bound changes, its cut loop, the local search, the branching decision.  The
    node order is the caller's (:func:`branch_and_cut`, or the workers of
    :mod:`._parallel`)."""

    def __init__(self, m: Model, h: highspy.Highs, *, incumbent: Callable[[], float],
                 offer: Callable[[np.ndarray, np.ndarray], None],
                 search_from: Callable[[list[int]], None],
                 to_bound: Callable[[float], float], integral: bool, scale: float,
                 deadline: float, max_rounds: int, heur_every: int, heur_first: int,
                 strong: int, purge_every: int, parent_basis: bool,
                 log: Callable[[str], None] | None):
        self.m, self.h = m, h
        self.incumbent, self.offer, self.search_from = incumbent, offer, search_from
        self.to_bound, self.integral, self.scale = to_bound, integral, scale
        self.deadline, self.max_rounds = deadline, max_rounds
        self.heur_every, self.heur_first, self.strong = heur_every, heur_first, strong
        self.purge_every, self.parent_basis, self.log = purge_every, parent_basis, log
        self.pseudo = _Pseudocosts(m.ne + m.n)
        self.searched: set[bytes] = set()
        self.rounded: set[bytes] = set()
        self.current: dict[int, tuple[float, float]] = {}
        self.cutoff_set = math.nan
        self.nodes = 0
        self.max_depth = 0
        self.iters = [0]
        self.warm = 0

    def prunable(self, b: float) -> bool:
        return prunable_bound(b, self.incumbent(), self.integral)

    def set_bounds(self, changes: dict[int, tuple[float, float]]) -> None:
        m, prev = self.m, self.current
        cols = set(prev) | set(changes)
        self.current = changes
        if not cols:
            return
        idx = np.fromiter(cols, np.int32, len(cols))
        lo = np.array([changes.get(c, (m.col_lb[c], m.col_ub[c]))[0] for c in idx.tolist()])
        hi = np.array([changes.get(c, (m.col_lb[c], m.col_ub[c]))[1] for c in idx.tolist()])
        # a global fixing found after the node was queued wins
        hi = np.minimum(hi, m.col_ub[idx])
        lo = np.minimum(lo, hi)
        self.h.changeColsBounds(len(idx), idx, lo, hi)

    def set_cutoff(self) -> None:
        """HiGHS's dual simplex stops at ``objective_bound``: a node LP above the cutoff
        ends early with ``kObjectiveBound`` (pruned)."""
        ub = self.incumbent()
        if ub == self.cutoff_set or not math.isfinite(ub):
            return
        cut = (ub - 1.0 + 1e-6) if self.integral else ub
        self.h.setOptionValue("objective_bound",
                              float(cut * self.scale + 1e-9 * max(1.0, abs(cut))))
        self.cutoff_set = ub

    def process(self, parent_lb: float, depth: int, changes: dict, how: tuple | None,
                saved: tuple | None) -> _Outcome:
        """Solve one node (bound changes ``changes`` from the global bounds; ``how``: the
        branching that made it, for the pseudocosts; ``saved``: a basis to start from)."""
        m, h, log = self.m, self.h, self.log
        n_real = m.n_real
        self.set_bounds(changes)
        if saved is not None and _restore_basis(m, h, saved):
            self.warm += 1
        self.set_cutoff()
        self.nodes += 1
        self.max_depth = max(self.max_depth, depth)
        node_lb, point = _solve_node(m, h, self.deadline, self.max_rounds, self.prunable,
                                     self.to_bound, self.iters)
        if how is not None and node_lb is not None:
            self.pseudo.observe(how[0], how[1], how[2], node_lb - parent_lb)
        if point is None:  # infeasible, pruned by bound, or out of time
            return _Outcome("open" if node_lb is None else "done")
        node_lb = max(node_lb, parent_lb)
        x, y = point
        if self.purge_every and (self.nodes - 1) % self.purge_every == 0:
            gone = m.purge_slack()  # slack rows slow every LP down
            if log is not None and gone:
                log(f"  tree: node {self.nodes} purged {gone} slack cut rows, "
                    f"{h.getNumRow() - m.n_base_rows} left")
        start = np.flatnonzero(y[:n_real] > 0.5)
        if ((self.nodes <= self.heur_first or self.nodes % self.heur_every == 0)
                and start.tobytes() not in self.rounded):  # the same markets as an earlier
            self.rounded.add(start.tobytes())  # search (at most in another order): skipped
            order = np.argsort(-y[:n_real], kind="stable")
            before = self.incumbent()
            self.search_from([int(v) for v in order if y[v] > 0.5])
            if log is not None and self.incumbent() < before:
                log(f"  tree: node {self.nodes} local search {before:.1f} -> "
                    f"{self.incumbent():.1f}")
            self.set_cutoff()
            if self.prunable(node_lb):
                return _Outcome("done", node_lb)
        cands = _candidates(m, x, y)
        if cands is None:  # integral with a subtour (tolerances): cut off, solve again
            self.nodes -= 1
            return _Outcome("again", node_lb)
        if len(cands) == 0:  # integral and no violated cut: one tour
            before = self.incumbent()
            self.offer(np.rint(x).astype(int), np.rint(y).astype(int))
            if log is not None and self.incumbent() < before:
                log(f"  tree: node {self.nodes} integral LP {before:.1f} -> "
                    f"{self.incumbent():.1f}")
            self.set_cutoff()
            return _Outcome("done", node_lb)
        if cands[0] < m.ne:  # every y integral: the visited set is fixed below this node
            key = np.flatnonzero(y[:n_real] > 0.5).tobytes()
            if key not in self.searched:  # its best tour, once per visited set
                self.searched.add(key)
                self.search_from([int(v) for v in np.flatnonzero(y[:n_real] > 0.5)])
                self.set_cutoff()
                if self.prunable(node_lb):
                    return _Outcome("done", node_lb)
        val_of = np.concatenate([x, y])
        col = self.pseudo.choose(cands, val_of, h, node_lb, self.to_bound, self.strong,
                                 self.deadline)
        val = float(val_of[col])
        frac = val - math.floor(val)
        lo_c, hi_c = changes.get(col, (m.col_lb[col], m.col_ub[col]))
        down = dict(changes)
        down[col] = (lo_c, float(math.floor(val)))
        up = dict(changes)
        up[col] = (float(math.ceil(val)), hi_c)
        kids = [(up, (col, 1, 1.0 - frac)), (down, (col, 0, frac))]
        if frac < 0.5:
            kids.reverse()
        basis = _save_basis(m, h) if self.parent_basis else None
        return _Outcome("branch", node_lb, kids, basis)

    def finish(self) -> None:
        """Back to the global bounds and no cutoff (the caller may go on with the model)."""
        self.set_bounds({})
        self.h.setOptionValue("objective_bound", math.inf)

    def result(self, open_lbs: list[float], root_lb: float) -> TreeResult:
        """The tree's result given the bounds of the nodes still open."""
        lb, closed = tree_bound(open_lbs, self.incumbent(), root_lb)
        return TreeResult(lb, self.nodes, closed, self.max_depth, self.iters[0], self.warm)


_BASIC = int(highspy.HighsBasisStatus.kBasic)
_STATUS = {int(v): v for v in (highspy.HighsBasisStatus.kLower, highspy.HighsBasisStatus.kBasic,
                               highspy.HighsBasisStatus.kUpper, highspy.HighsBasisStatus.kZero,
                               highspy.HighsBasisStatus.kNonbasic)}


def _save_basis(m: Model, h: highspy.Highs) -> tuple | None:
    """The current basis, compact and picklable (it travels between processes,
    :mod:`._parallel`): the column and base-row statuses (``int8``) and the pool key and
    status of every nonbasic cut row (a cut row not listed was basic). ``None`` if HiGHS has
    no valid basis or the rows are not the base rows and the pool's."""
    b = h.getBasis()
    if not b.valid or len(b.row_status) != m.n_base_rows + len(m.row_keys):
        return None
    cols = np.fromiter(map(int, b.col_status), np.int8, len(b.col_status))
    rows = np.fromiter(map(int, b.row_status), np.int8, len(b.row_status))
    cut = rows[m.n_base_rows:]
    nonbasic = [(m.row_keys[i], int(cut[i])) for i in np.flatnonzero(cut != _BASIC).tolist()]
    return cols, rows[: m.n_base_rows].copy(), nonbasic


def _restore_basis(m: Model, h: highspy.Highs, saved: tuple) -> bool:
    """Set a basis stored by :func:`_save_basis` on the current rows. Its nonbasic cut rows
    that are not in the pool (purged since, or never separated by this process) are put back
    first (:meth:`Model.add_pool_rows`, rebuilt from their keys): every cut is valid for
    every tour, so adding one never cuts off a tour. Then the base rows and the listed cut
    rows get their stored status, every other cut row is basic (its slack), and the stored
    basic cut rows no longer present are dropped with their row: one basic variable per row
    by construction. Returns ``False`` (nothing set) if the columns or rows do not match
    (flow rows) or HiGHS refuses the basis."""
    cols, base_rows, nonbasic = saved
    base = m.n_base_rows
    if len(cols) != h.getNumCol() or h.getNumRow() != base + len(m.row_keys):
        return False
    m.add_pool_rows([k for k, _ in nonbasic])
    status_of = dict(nonbasic)
    rows = base_rows.tolist() + [status_of.get(k, _BASIC) for k in m.row_keys]
    col_list = cols.tolist()
    if col_list.count(_BASIC) + rows.count(_BASIC) != len(rows):  # pragma: no cover - guard
        return False
    b = highspy.HighsBasis()
    b.col_status = [_STATUS[v] for v in col_list]
    b.row_status = [_STATUS[v] for v in rows]
    b.valid = True
    return h.setBasis(b) == highspy.HighsStatus.kOk


def _solve_node(m: Model, h: highspy.Highs, deadline: float, max_rounds: int,
                prunable: Callable[[float], bool], to_bound: Callable[[float], float],
                iters: list[int] | None = None):
    """The node's cut loop: ``(bound, (x, y))``, ``(bound, None)`` if pruned or infeasible,
    ``(None, None)`` if out of time. ``iters[0]`` counts the simplex iterations."""
    iters = [0] if iters is None else iters
    last = -math.inf
    stall = 0
    for _ in range(max_rounds):
        left = deadline - time.perf_counter()
        if left <= 0:
            return None, None
        set_time_limit(h, left)
        h.run()
        iters[0] += h.getInfo().simplex_iteration_count
        ms = h.getModelStatus()
        if ms in _PRUNED:
            return math.inf, None
        if ms != highspy.HighsModelStatus.kOptimal:
            return None, None
        obj = h.getInfo().objective_function_value
        b = to_bound(obj)
        if prunable(b):
            return b, None
        col = np.asarray(h.getSolution().col_value)
        x, y, z = m.split(col)
        added = m.separate(x, y, integral=False, deadline=deadline, families=m.families, z=z)
        if added == 0:
            return b, (x, y)
        stall = stall + 1 if obj < last + 1e-5 * max(1.0, abs(obj)) else 0
        last = obj
        if stall >= 2:
            break
    # cuts were added in the last round: re-solve once so that the point is the LP's
    left = deadline - time.perf_counter()
    if left <= 0:
        return None, None
    set_time_limit(h, left)
    h.run()
    iters[0] += h.getInfo().simplex_iteration_count
    ms = h.getModelStatus()
    if ms in _PRUNED:
        return math.inf, None
    if ms != highspy.HighsModelStatus.kOptimal:
        return None, None
    b = to_bound(h.getInfo().objective_function_value)
    if prunable(b):
        return b, None
    col = np.asarray(h.getSolution().col_value)
    x, y, _ = m.split(col)
    return b, (x, y)


def _candidates(m: Model, x: np.ndarray, y: np.ndarray) -> np.ndarray | None:
    """Branching candidates (column indices): the fractional market ``y``, else the
    fractional ``x``; empty if the point is integral and one tour, ``None`` if it is
    integral but cuts were still violated (added; the node must be solved again)."""
    fy = np.abs(y - np.rint(y))
    fy[m.root] = 0.0
    if m.dummy is not None:
        fy[m.dummy] = 0.0
    cy = np.flatnonzero(fy > _INT_TOL)
    if len(cy):
        return m.yoff + cy
    fx = np.abs(x - np.rint(x))
    cx = np.flatnonzero(fx > _INT_TOL)
    if len(cx):
        return cx
    # integral: one tour unless a component without the root is visited (the separation
    # is exact on integral points, so this only guards against tolerances)
    if m.separate(np.rint(x), np.rint(y), integral=True) > 0:
        return None
    return cx


class _Pseudocosts:
    """Per-column average bound gain per unit change, down (0) and up (1); strong
    branching (a few dual simplex iterations per side) on the candidates not yet seen."""

    def __init__(self, ncol: int):
        self.sum = np.zeros((2, ncol))
        self.cnt = np.zeros((2, ncol))

    def observe(self, col: int, side: int, delta: float, gain: float) -> None:
        if delta > _INT_TOL and math.isfinite(gain):
            self.sum[side, col] += max(gain, 0.0) / delta
            self.cnt[side, col] += 1

    def _mean(self, side: int) -> float:
        c = self.cnt[side].sum()
        return float(self.sum[side].sum() / c) if c else 1.0

    def choose(self, cands: np.ndarray, val: np.ndarray, h: highspy.Highs, node_lb: float,
               to_bound: Callable[[float], float], strong: int, deadline: float) -> int:
        f = val[cands] - np.floor(val[cands])
        est = np.empty((2, len(cands)))
        for side in (0, 1):
            cnt = self.cnt[side, cands]
            mean = np.where(cnt > 0, self.sum[side, cands] / np.maximum(cnt, 1), self._mean(side))
            est[side] = mean * (f if side == 0 else 1.0 - f)
        unknown = np.flatnonzero((self.cnt[0, cands] == 0) | (self.cnt[1, cands] == 0))
        if strong and len(unknown) and time.perf_counter() < deadline:
            closest = unknown[np.argsort(np.abs(f[unknown] - 0.5), kind="stable")][:strong]
            basis = h.getBasis()
            h.setOptionValue("simplex_iteration_limit", _SB_ITER)
            try:
                for t in closest.tolist():
                    col = int(cands[t])
                    lo, hi = h.getLp().col_lower_[col], h.getLp().col_upper_[col]
                    v = float(val[col])
                    for side, (a, b) in enumerate(((lo, math.floor(v)), (math.ceil(v), hi))):
                        h.changeColBounds(col, float(a), float(b))
                        h.run()
                        ms = h.getModelStatus()
                        if ms in _PRUNED:
                            gain = math.inf
                        elif ms in (highspy.HighsModelStatus.kOptimal,
                                    highspy.HighsModelStatus.kIterationLimit):
                            gain = max(0.0, to_bound(h.getInfo().objective_function_value)
                                       - node_lb)
                        else:
                            gain = 0.0
                        est[side, t] = gain
                        delta = (v - math.floor(v)) if side == 0 else (math.ceil(v) - v)
                        if ms == highspy.HighsModelStatus.kOptimal:
                            self.observe(col, side, delta, gain)
                        h.changeColBounds(col, float(lo), float(hi))
                        h.setBasis(basis)
            finally:
                h.setOptionValue("simplex_iteration_limit", 2_147_483_647)
        score = np.maximum(est[0], 1e-6) * np.maximum(est[1], 1e-6)
        return int(cands[int(np.argmax(score))])
