"""Branch-and-cut for the TPP on HiGHS: the solve loop (the model is in ``._formulation``).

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

from ._formulation import Model
from ._tour import cycle_from_edges, improve_route, route_length

__all__ = ["RawResult", "solve_arrays"]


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
    m = Model(np.asarray(d, float), root, price, quantity, demand, open_path)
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

    everything = m.purchase(list(range(m.n_real)))  # every market: feasible by construction
    consider(list(range(m.n_real)))
    y_lp = None
    # the cheapest purchase with every market open, routing 0: a bound before any LP is solved
    lb, stall, last = everything[0], 0, -math.inf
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


def _drop_nodes(m: Model, route, rc, pc, z, closed):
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


def _log(msg: str) -> None:
    if os.environ.get("SH_OPT_TPP_DEBUG"):
        print(msg, file=sys.stderr, flush=True)


def _orient_open(full: list[int], root: int, dummy: int) -> list[int]:
    """The open path root -> ... -> end, from the cycle through the root and the dummy."""
    if len(full) > 1 and full[1] == dummy:
        return [root] + full[2:][::-1]
    return [v for v in full if v != dummy]
