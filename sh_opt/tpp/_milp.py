"""Branch-and-cut for the TPP on HiGHS: the solve loop (the model is in ``._formulation``).

Variables (symmetric formulation of Laporte, Riera-Ledesma and Salazar-Gonzalez, 2003):
``x_e`` edge use (``{0,1}``; ``{0,1,2}`` on edges at the root, for two-node tours), ``y_i``
node visited (``y_root = 1``), ``z_ik >= 0`` units of product ``k`` bought at ``i``.
An open path is a closed tour through a dummy node joined to every node at cost 0 whose edge
to the root is forced.

The loop (see ``formulations/tpp.md``, which also says why a cut loop around HiGHS's MIP and
not a callback: HiGHS 1.16 has no lazy-constraint or user-cut callback):

1. an incumbent by local search (every market, then drop/add moves);
2. root cutting planes on the LP (linking, GSEC, connectivity, cover cuts, separated on
   fractional points by max-flow and a knapsack DP) until nothing is violated or the bound
   stalls; LP rounding and local search from the LP's ``y``;
3. reduced-cost fixing against the incumbent (edges and nodes that cannot be in a better
   solution get upper bound 0);
4. the tree: ours (:mod:`._bnb`: HiGHS solves the node LPs, our cuts at every node; the
   default up to 60 nodes, and above where the root gap is below :data:`SMALL_GAP` or
   exceeds :data:`HARD_GAP`) or
   HiGHS branch-and-bound on the relaxation, where a callback interrupts it as soon as it
   finds an integer point with a subtour, whose components
   become cuts (and whose visited set seeds the local search); re-solved until its optimum
   is one tour or the time runs out.

Every HiGHS run gets the remaining time as its limit and a callback that interrupts it at
the deadline; the deadline is checked between rounds; the best tour is kept (never replaced
by a worse one) and its history returned. Set ``SH_OPT_TPP_DEBUG=1`` to log each phase on
stderr; ``SH_OPT_TPP_FAMILIES=link,gsec,conn,cover,fcover`` (measurement only) chooses the
cut families separated (the flow covers are off by default, ``formulations/tpp.md``).
"""

from __future__ import annotations

import math
import os
import sys
import time
from dataclasses import dataclass, field

import highspy
import numpy as np
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import connected_components

from ._bnb import branch_and_cut
from ._formulation import Model, set_time_limit
from ._parallel import branch_and_cut_parallel, tree_workers
from ._tour import (
    PurchaseTable,
    _nearest_neighbour,
    cycle_from_edges,
    improve_tpp,
    kick_search,
    route_length,
)

__all__ = ["RawResult", "solve_arrays"]

CONNECTIVITY = ("auto", "flow", "cuts")
TREES = ("auto", "ours", "highs")
AUTO_TREE_MAX_NODES = 60  # "auto": our tree up to this many nodes, HiGHS's MILP above
HARD_GAP = 0.09  # "auto" above 60 nodes: a root gap above this goes to pconn and our tree
SMALL_GAP = 0.015  # "auto" above 60 nodes: a root gap below this goes to our tree (dives)
# the hard-gap path's tree: separation rounds per node and the parent's basis for a node taken
# from the queue (measured on CapEuclideo.100.50.95.5, formulations/tpp.md, "tpp8")
HARD_ROUNDS = 3
# and before it, this many kicks of an iterated local search (``_tour.kick_search``, seed 0),
# adding markets with probability proportional to max(root LP y, HARD_KICK_FLOOR)
HARD_KICKS = 400
HARD_KICK_FLOOR = 0.02
_MIP_OPTIONS: dict[str, bool | float] = {
    "mip_allow_restart": False,
    "mip_heuristic_effort": 0.0,
    "mip_heuristic_run_rins": False,
    "mip_heuristic_run_rens": False,
    "mip_heuristic_run_feasibility_jump": False,
}


@dataclass
class RawResult:
    """What the solve loop returns (indices are those of the input arrays).

    ``history`` lists ``(seconds, cost)`` each time the incumbent improved (strictly
    decreasing costs); ``cut_counts`` the cuts added per family.
    """

    route: list[int]
    routing_cost: float
    purchase_cost: float
    lower_bound: float
    status: str
    runtime_s: float
    iterations: int
    cuts: int
    history: list[tuple[float, float]] = field(default_factory=list)
    cut_counts: dict[str, int] = field(default_factory=dict)
    fixed: int = 0
    flow_added: bool = False  # "auto" switched to flow rows after subtour restarts
    hard_gap: bool = False  # the hard-gap rule fired (pconn cuts, our tree, best bound)
    small_gap: bool = False  # the small-gap rule fired (our tree with dives)
    tree_workers: int = 1  # processes of our tree (more than 1: the hard-gap tree, _parallel)


@dataclass
class _RootRun:
    """What one root cut loop returns: its bound, the rounds done so far (the earlier
    loops' included) and the columns it fixed by reduced cost."""

    lower_bound: float
    rounds: int
    fixed: int


class _Incumbent:
    """The best tour found so far; :meth:`offer` never lets it get worse."""

    def __init__(self, t0: float):
        self.t0 = t0
        self.cost = math.inf
        self.route: list[int] = []
        self.rc = self.pc = math.inf
        self.history: list[tuple[float, float]] = []

    def offer(self, route: list[int], rc: float, pc: float) -> bool:
        total = rc + pc
        if not total < self.cost - 1e-9 * max(1.0, abs(total)):
            return False
        self.cost, self.route, self.rc, self.pc = total, list(route), rc, pc
        self.history.append((time.perf_counter() - self.t0, total))
        return True


def solve_arrays(d, root, price, quantity, demand, *, open_path, time_limit=None,
                 integral=False, connectivity="auto", max_root_rounds=300,
                 flow_after: int = 2, tree: str = "auto",
                 local_search: bool = True, workers: int | None = None) -> RawResult:
    """Solve one TPP given as arrays (see :func:`sh_opt.tpp.solve` for the meaning).

    ``connectivity``: ``"auto"`` and ``"cuts"`` re-solve the MILP after cutting off each
    integer subtour point (``auto`` interrupts HiGHS at the first such point, ``cuts`` lets
    it finish); ``"flow"`` adds single-commodity flow rows before branching, so that every
    integer point is one tour. All are exact; ``benchmarks/bench_tpp.py`` measures them.
    ``flow_after``: in ``"auto"`` mode, the flow rows are added once this many MILP runs
    have been interrupted by a subtour point (``formulations/tpp.md``).
    ``tree``: ``"ours"`` (:mod:`._bnb`), ``"highs"`` (HiGHS's MILP, with ``connectivity``)
    or ``"auto"`` (ours up to :data:`AUTO_TREE_MAX_NODES` nodes, HiGHS's above unless the
    root gap exceeds :data:`HARD_GAP`: then ``pconn`` rows, a second root loop and our tree,
    best bound first; ``RawResult.hard_gap``; ``formulations/tpp.md``, "the hard-gap rule";
    or is below :data:`SMALL_GAP`: then our tree with dives, ``RawResult.small_gap``, "the
    small-gap rule"). ``SH_OPT_TPP_HARD_GAP`` / ``SH_OPT_TPP_SMALL_GAP`` override the
    thresholds (measurement only).
    ``local_search=False`` keeps only the first tour (every market, nearest neighbour) and
    the tours of integral points: tests use it so that the tree must find the optimum itself.
    ``workers``: processes for the hard-gap rule's tree (:func:`._parallel.tree_workers`:
    ``None`` means ``SH_OPT_TPP_WORKERS`` or the usable cores, at most 2; 1 is the serial
    tree; it is serial anyway where forking is not safe).
    """
    if tree not in TREES:
        raise ValueError(f"tree={tree!r} not understood; expected auto, ours or highs")
    auto = tree == "auto"
    if tree == "auto":  # measured (formulations/tpp.md, "Our own tree")
        tree = "ours" if len(d) <= AUTO_TREE_MAX_NODES else "highs"
    if connectivity not in CONNECTIVITY:
        raise ValueError(
            f"connectivity={connectivity!r} not understood; expected auto, flow or cuts"
        )
    t0 = time.perf_counter()
    deadline = t0 + (time_limit if time_limit is not None else math.inf)
    demand = np.asarray(demand)
    if not np.any(demand > 0):
        return RawResult([root], 0.0, 0.0, 0.0, "OPTIMAL", time.perf_counter() - t0, 0, 0,
                         [(0.0, 0.0)])
    d = d0 = np.asarray(d, float)
    price = price0 = np.asarray(price, float)
    # HiGHS reads |c| >= 1e20 as infinite and loses precision long before: costs beyond 1e9
    # are scaled by a power of two (exact) so that the largest is about 1e6; the data is then
    # not integral any more and "optimal" needs the bound within 1e-9 of the original units
    big = max([float(np.max(a[np.isfinite(a)], initial=0.0)) for a in (d, price)])
    scale = 1.0
    if big > 1e9:
        scale = 2.0 ** -math.ceil(math.log2(big / 1e6))
        d, price, integral = d * scale, price * scale, False
    m = Model(d, root, price, quantity, demand, open_path)
    m.sparse_rows = tree == "ours"  # HiGHS's MILP path keeps the rows it was measured with

    def root_gap(lower: float, upper: float) -> float | None:
        """The root gap ``(upper - lower) / max(|lower|, 1)`` where the gap rules apply
        (``tree="auto"`` above :data:`AUTO_TREE_MAX_NODES` nodes, an incumbent known), else
        ``None``: above :data:`HARD_GAP` the hard-gap rule (pconn cuts, our tree best bound
        first), below :data:`SMALL_GAP` the small-gap rule (our tree with dives)."""
        if not (auto and tree == "highs" and math.isfinite(upper)):
            return None
        return (upper - lower) / max(abs(lower), 1.0)
    fam = os.environ.get("SH_OPT_TPP_FAMILIES")
    if fam:
        m.families = tuple(fam.split(","))
    h = m.h
    closed = not open_path
    n = m.n_real
    dist = d0  # heuristics and the incumbent work in the original units
    table = PurchaseTable(price0, np.asarray(quantity), demand)

    def bound(v: float) -> float:
        """A HiGHS bound (scaled units) in the original units; on scaled data it loses a
        margin of 1e-6 scaled units (HiGHS's tolerances), so it stays valid."""
        if scale == 1.0:
            return v
        return (v - 1e-6 * max(1.0, abs(v))) / scale
    inc = _Incumbent(t0)
    tol_int = integral

    def left() -> float:
        return deadline - time.perf_counter()

    def search_from(visited, cand=None, max_moves: int = 10_000) -> None:
        """Local search from a visited set (root first); offer the result. Bounded by moves,
        not by a share of the time, so that the run is the same whatever the time limit up
        to where the limit cuts it (more time never gives a worse incumbent)."""
        if left() <= 0 or not local_search:
            return
        start = [root] + [int(v) for v in visited if v != root]
        route, rc, pc = improve_tpp(start, dist, table, closed, candidates=cand,
                                    deadline=deadline, max_moves=max_moves)
        if math.isfinite(pc):
            inc.offer(route, rc, pc)

    # bound before any LP: the cheapest purchase with every market open (routing >= 0)
    everything = np.ones((1, n), bool)
    lb = float(table.cost(everything)[0])
    if not math.isfinite(lb):
        return RawResult([], math.nan, math.nan, math.inf, "INFEASIBLE",
                         time.perf_counter() - t0, 0, 0)
    # 1. a first incumbent: every market, improved by at most n/2 drop/add moves (the LP
    # rounding below usually does much better)
    order = _nearest_neighbour([root] + [v for v in range(n) if v != root], dist)
    inc.offer(order, route_length(order, dist, closed), lb)  # feasible whatever the time
    search_from(order, max_moves=n // 2)
    _log(f"start: lb={lb:.3f} incumbent={inc.cost:.3f} t={time.perf_counter() - t0:.2f}")

    def proven(bound: float) -> bool:
        """``bound`` (the current lower bound) proves the incumbent optimal."""
        b = math.ceil(bound - 1e-6) if tol_int else bound
        return b >= inc.cost - 1e-9 * max(1.0, abs(inc.cost))

    # 2. root cutting planes, with LP rounding and reduced-cost fixing along the way
    def root_loop(first: int, lower: float) -> _RootRun:
        """Cut rounds on the root LP until nothing is violated, the incumbent is proven or
        the bound stalls for 10 rounds; ``first``: the number of rounds done before,
        ``lower``: the bound before. Returns the bound, the round count and the number of
        columns fixed by reduced cost in these rounds."""
        rounds, last, stall, fixed_now = first, -math.inf, 0, 0
        heur_rounds = {first + r for r in (2, 5, 10, 20, 40, 80, 160)}
        while rounds < max_root_rounds + first and left() > 0:
            set_time_limit(h, left())
            h.run()
            rounds += 1
            if h.getModelStatus() != highspy.HighsModelStatus.kOptimal:
                break
            col = np.asarray(h.getSolution().col_value)
            obj = h.getInfo().objective_function_value
            lower = max(lower, bound(obj))
            x, y, z = m.split(col)
            if proven(lower):
                break
            if rounds in heur_rounds:
                _round(search_from, y[:n])
            if math.isfinite(inc.cost):  # duals of this LP: fix before new rows are added
                fixed_now += _fix_by_reduced_cost(m, h, inc.cost * scale, tol_int)
            ta = time.perf_counter()
            added = m.separate(x, y, integral=False, deadline=deadline, families=m.families,
                               z=z)
            _log(f"  round {rounds}: lp={obj:.3f} cuts={added} "
                 f"sep={time.perf_counter() - ta:.2f}s fixed={fixed_now} t={ta - t0:.2f}")
            if added == 0 and rounds not in heur_rounds:
                _round(search_from, y[:n])
            if added == 0 or proven(lower):
                break
            stall = stall + 1 if obj < last + 1e-6 * max(1.0, abs(obj)) else 0
            last = obj
            if stall >= 10:
                break
        _log(f"root: lb={lower:.3f} rounds={rounds} cuts={m.family_counts} "
             f"fixed={fixed_now} t={time.perf_counter() - t0:.2f} "
             f"incumbent={inc.cost:.3f}")
        return _RootRun(lower, rounds, fixed_now)

    run = root_loop(0, lb)
    lb, fixed = run.lower_bound, run.fixed
    dive, hard, small = True, False, False
    gap = root_gap(lb, inc.cost)
    hard_at = float(os.environ.get("SH_OPT_TPP_HARD_GAP", HARD_GAP))
    small_at = float(os.environ.get("SH_OPT_TPP_SMALL_GAP", SMALL_GAP))
    if gap is not None and gap > hard_at and "pconn" not in m.families and left() > 0:
        # a hard file (formulations/tpp.md, "The hard-gap rule"): purchase connectivity cuts
        # at the root, then our tree, best bound first
        tree, dive, hard = "ours", False, True
        m.families = (*m.families, "pconn")
        m.sparse_rows = True
        _log(f"hard gap: {(inc.cost - lb) / max(abs(lb), 1e-9):.4f}; pconn and our tree")
        run = root_loop(run.rounds, lb)
        lb, fixed = run.lower_bound, fixed + run.fixed
        if local_search and math.isfinite(inc.cost) and left() > 0:
            # kicks from the root LP: the tree proves much sooner from the optimum (tpp8)
            col = np.asarray(h.getSolution().col_value)  # the root loop's last LP point
            weights = np.clip(m.split(col)[1][:n], HARD_KICK_FLOOR, 1.0)
            before = inc.cost
            inc.offer(*kick_search(inc.route, dist, table, closed, weights=weights,
                                   kicks=HARD_KICKS, deadline=deadline))
            _log(f"kicks: {before:.3f} -> {inc.cost:.3f} t={time.perf_counter() - t0:.2f}")
    elif gap is not None and gap < small_at and left() > 0 and not proven(lb):
        # a small root gap (formulations/tpp.md, "The small-gap rule"): HiGHS's MILP with
        # flow rows was measured slower there than our tree
        tree, small = "ours", True
        m.sparse_rows = True
        _log(f"small gap: {(inc.cost - lb) / max(abs(lb), 1e-9):.4f}; our tree")

    def offer_point(xr: np.ndarray, yr: np.ndarray) -> None:
        """Offer the tour of an integral one-tour point (its greedy purchase)."""
        route = cycle_from_edges(root, {m.edges[k]: int(xr[k])
                                        for k in np.flatnonzero(xr).tolist()})
        if open_path:
            route = _orient_open(route, root, m.dummy)
        mask = np.zeros(n, bool)
        mask[route] = True
        inc.offer(route, route_length(route, dist, closed), float(table.cost(mask[None, :])[0]))

    # 3. the tree: ours (LPs by HiGHS, our cuts at every node) or HiGHS's MILP (4.)
    status, iterations, flow_added, n_workers = "TIME_LIMIT", 0, False, 1
    if proven(lb):
        status = "OPTIMAL"
    elif tree == "ours" and left() > 0:
        common = dict(incumbent=lambda: inc.cost, offer=offer_point, search_from=search_from,
                      to_bound=bound, root_lb=lb, integral=tol_int, scale=scale,
                      deadline=deadline, purge_every=10 if n > 60 else 0,
                      heur_every=10 if dive else 1, max_rounds=HARD_ROUNDS if hard else 1,
                      parent_basis=hard or os.environ.get("SH_OPT_TPP_PARENT_BASIS") == "1",
                      log=_log if os.environ.get("SH_OPT_TPP_DEBUG") else None)
        n_workers = tree_workers(workers) if hard else 1
        if n_workers > 1:  # the hard-gap tree (best bound first) on several processes (tpp8)
            res = branch_and_cut_parallel(m, h, workers=n_workers,
                                          tour=lambda: (inc.route, inc.rc, inc.pc),
                                          accept=lambda t: inc.offer(*t), **common)
        else:
            res = branch_and_cut(m, h, dive_first=dive, **common)
        iterations = res.nodes
        lb = max(lb, res.lower_bound)
        _log(f"tree x{n_workers}: nodes={res.nodes} depth={res.max_depth} "
             f"closed={res.closed} lp_iterations={res.lp_iterations} "
             f"warm_starts={res.warm_starts} lb={lb:.3f} incumbent={inc.cost:.3f} "
             f"t={time.perf_counter() - t0:.2f}")
        if res.closed or proven(lb):
            status = "OPTIMAL"
            lb = max(lb, inc.cost)
    elif tree == "highs":
        ints = np.concatenate([np.arange(m.ne), m.yoff + np.arange(m.n)]).astype(np.int32)
        h.changeColsIntegrality(len(ints), ints, np.ones(len(ints), np.uint8))
        if connectivity == "flow":
            m.add_flow()
        if os.environ.get("SH_OPT_TPP_DEBUG") == "2":
            h.setOptionValue("output_flag", True)
        # measured (formulations/tpp.md): HiGHS's restarts redo the root cut loop, and its
        # sub-MIP heuristics cost more than they give once our incumbent is good
        for key, value in _MIP_OPTIONS.items():
            h.setOptionValue(key, value)
        for opt in os.environ.get("SH_OPT_TPP_HOPT", "").split(","):
            if opt:
                k, v = opt.split("=")
                h.setOptionValue(k, float(v) if "." in v else (int(v) if v.isdigit() else v))
        h.setOptionValue("mip_rel_gap", 0.0)
        h.setOptionValue("mip_abs_gap", 1.0 - 1e-6 if tol_int else 1e-7)
        found: list[np.ndarray] = []
        stop = {"now": False}

        def on_solution(e) -> None:
            sol = np.asarray(e.data_out.mip_solution)
            if len(sol) < m.zoff:
                return
            if _components(m, sol[: m.ne]) > 1:
                found.append(sol.copy())
                if connectivity == "auto":
                    stop["now"] = True

        def on_interrupt(e) -> None:  # the flag persists in HiGHS: set it both ways
            e.interrupt(bool(stop["now"] or time.perf_counter() > deadline))

        subtour_runs = 0
        h.cbMipImprovingSolution.subscribe(on_solution)
        h.cbMipInterrupt.subscribe(on_interrupt)
        while left() > 0:
            found.clear()
            stop["now"] = False
            cutoff = scale * (inc.cost + (0.5 if tol_int else 1e-7 * max(1.0, abs(inc.cost))))
            h.setOptionValue("objective_bound", float(cutoff))
            set_time_limit(h, left())
            h.run()
            iterations += 1
            info = h.getInfo()
            ms = h.getModelStatus()
            _log(f"mip {iterations}: {ms} obj={info.objective_function_value:.3f} "
                 f"bound={info.mip_dual_bound:.3f} nodes={info.mip_node_count} "
                 f"subtours={len(found)} t={time.perf_counter() - t0:.2f}")
            finished = ms in (highspy.HighsModelStatus.kOptimal,
                              highspy.HighsModelStatus.kInfeasible)
            run_ub = inc.cost  # every solution cheaper than this was in the run's domain
            if ms == highspy.HighsModelStatus.kInfeasible and scale == 1.0:
                lb = max(lb, run_ub)  # nothing below the cutoff: the incumbent is optimal
            elif finished and math.isfinite(info.mip_dual_bound):
                lb = max(lb, min(bound(info.mip_dual_bound), run_ub))
            new_cuts = 0
            for sol in found:
                x, y, _ = m.split(sol)
                new_cuts += m.separate(np.rint(x), np.rint(y), integral=True)
                search_from([v for v in range(n) if y[v] > 0.5])
            if info.primal_solution_status == 2:
                col = np.asarray(h.getSolution().col_value)
                x, y, _ = m.split(col)
                xr = np.rint(x).astype(int)
                _log(f"  final point: components={_components(m, xr)}")
                if _components(m, xr) == 1:
                    route = cycle_from_edges(root, {m.edges[k]: int(xr[k])
                                                    for k in np.flatnonzero(xr).tolist()})
                    if open_path:
                        route = _orient_open(route, root, m.dummy)
                    mask = np.zeros(n, bool)
                    mask[route] = True
                    inc.offer(route, route_length(route, dist, closed),
                              float(table.cost(mask[None, :])[0]))
                else:
                    new_cuts += m.separate(xr.astype(float), np.rint(y), integral=True)
                    search_from([v for v in range(n) if y[v] > 0.5])
            if proven(lb):
                status = "OPTIMAL"
                break
            if left() <= 0 or ms == highspy.HighsModelStatus.kTimeLimit:
                break
            subtour_runs += bool(found)
            if (connectivity == "auto" and m.foff is None and subtour_runs >= flow_after
                    and new_cuts):
                # measured (formulations/tpp.md): after a few subtour restarts, flow rows
                # end them (each restart redoes HiGHS's root)
                m.add_flow()
                flow_added = True
                _log("mip: flow rows added")
            if new_cuts == 0:  # pragma: no cover - a finished run without a new cut is proven
                _log("mip: no new cut and not proven; stopping")
                break
    if not inc.route:
        return RawResult([], math.nan, math.nan, lb, status, time.perf_counter() - t0,
                         iterations, m.n_cuts, inc.history, dict(m.family_counts), fixed,
                         flow_added, hard, small, n_workers)
    total, rc, pc = inc.cost, inc.rc, inc.pc
    if tol_int:  # integer data: the objective is an integer, so is the best bound
        total, rc, pc = float(round(total)), float(round(rc)), float(round(pc))
        lb = math.ceil(lb - 1e-6) if math.isfinite(lb) else lb
    if status == "OPTIMAL":
        lb = total
    return RawResult(inc.route, rc, pc, float(min(lb, total)), status,
                     time.perf_counter() - t0, iterations, m.n_cuts, inc.history,
                     dict(m.family_counts), fixed, flow_added, hard, small, n_workers)


def _round(search_from, y: np.ndarray) -> None:
    """LP rounding: local search from the nodes with ``y > 1/2``, then from all with
    ``y > 0`` (by decreasing ``y``)."""
    order = np.argsort(-y, kind="stable").tolist()
    search_from([v for v in order if y[v] > 0.5])
    search_from([v for v in order if y[v] > 1e-3])


def _components(m: Model, x: np.ndarray) -> int:
    """Number of connected components (with at least one edge) of the support of ``x``,
    counting the root's component even if the root is isolated."""
    on = x > 0.5
    g = csr_matrix((np.ones(int(on.sum())), (m.ei[on], m.ej[on])), shape=(m.n, m.n))
    _, label = connected_components(g, directed=False)
    used = np.zeros(m.n, bool)
    used[m.ei[on]] = True
    used[m.ej[on]] = True
    used[m.root] = True
    return len(np.unique(label[used]))


def _fix_by_reduced_cost(m: Model, h, ub: float, integral: bool) -> int:
    """Set to 0 the edge and node columns at 0 in the last LP whose reduced cost shows that
    no solution cheaper than ``ub`` (by 1 on integer data) uses them; return how many."""
    sol = h.getSolution()
    if not sol.dual_valid:
        return 0
    lp = h.getInfo().objective_function_value
    rc = np.asarray(sol.col_dual)
    val = np.asarray(sol.col_value)
    limit = ub - (1.0 - 1e-6) if integral else ub
    slack = 1e-6 * max(1.0, abs(ub))
    cols = np.arange(m.zoff)  # x and y columns
    lb = m.col_lb[cols]
    can = (val[cols] <= lb + 1e-9) & (lb == 0) & (rc[cols] > 0) & (m.col_ub[cols] > 0)
    can &= lp + rc[cols] > limit + slack
    idx = cols[can].astype(np.int32)
    if len(idx):
        h.changeColsBounds(len(idx), idx, np.zeros(len(idx)), np.zeros(len(idx)))
        m.col_ub[idx] = 0.0
    return int(len(idx))


def _log(msg: str) -> None:
    if os.environ.get("SH_OPT_TPP_DEBUG"):
        print(msg, file=sys.stderr, flush=True)


def _orient_open(full: list[int], root: int, dummy: int) -> list[int]:
    """The open path root -> ... -> end, from the cycle through the root and the dummy."""
    if len(full) > 1 and full[1] == dummy:
        return [root] + full[2:][::-1]
    return [v for v in full if v != dummy]
