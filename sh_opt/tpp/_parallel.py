"""Best-bound-first branch-and-cut on several processes (the hard-gap path of :mod:`._milp`).

HiGHS holds the GIL while it solves (two LPs in two threads take the time of two in one,
measured), so the workers are processes: forked after the root loop, each inherits the model,
its HiGHS object with the root LP, basis and cut pool, and the incumbent. The parent keeps the
queue of open nodes, best bound first, and hands them out one at a time; a worker processes a
node exactly as the serial tree does (:meth:`sh_opt.tpp._bnb._Tree.process`) and sends back
its bound, its two children's bound changes, its final basis, and any better tour it found.
The basis goes with each child to whichever worker gets it: the worker first puts back the
basis's tight cut rows that its own pool lacks (rebuilt from their keys, the same in every
process), so every node but the root starts from its parent's basis (``warm_starts``).

*Exact*, as the serial tree (``formulations/tpp.md``, "Our own tree"): every cut of every
worker's pool is valid for every tour, so a node's LP bound is a bound of its subtree whatever
pool computed it; a node is pruned only against a tour that exists (the best any worker has
reported, or the worker's own); the global bound is the least bound of the queued nodes and of
the nodes in flight, so a time limit returns a valid bound. The node order depends on which
worker returns first, so the node count (not the optimum) can differ between runs.

Used only where forking is safe: a fork start method, a process that may have children (not
a daemonic pool worker), and no other thread running (a fork copies locks held by other
threads). :func:`tree_workers` decides; otherwise the serial tree runs.
"""

from __future__ import annotations

import heapq
import math
import multiprocessing as mp
import os
import threading
import time
import traceback
from collections.abc import Callable
from multiprocessing.connection import wait

import highspy
import numpy as np

from ._bnb import TreeResult, _Tree, prunable_bound, tree_bound
from ._formulation import Model

__all__ = ["branch_and_cut_parallel", "tree_workers"]

_GRACE_S = 2.0  # after the deadline: how long to wait for the nodes in flight


def tree_workers(requested: int | None = None) -> int:
    """How many worker processes the hard-gap tree uses: ``requested`` (or the environment
    variable ``SH_OPT_TPP_WORKERS``, else the usable cores, at most 2), and 1 (the serial
    tree) where forking is not safe or not possible."""
    if requested is None:
        env = os.environ.get("SH_OPT_TPP_WORKERS")
        if env is not None:
            requested = int(env)
        else:
            cores = len(os.sched_getaffinity(0)) if hasattr(os, "sched_getaffinity") else 1
            requested = min(2, cores)
    if requested <= 1 or "fork" not in mp.get_all_start_methods():
        return 1
    if mp.current_process().daemon or threading.active_count() > 1:
        return 1
    return int(requested)


def branch_and_cut_parallel(m: Model, h: highspy.Highs, *, workers: int,
                            incumbent: Callable[[], float],
                            offer: Callable[[np.ndarray, np.ndarray], None],
                            search_from: Callable[[list[int]], None],
                            to_bound: Callable[[float], float], root_lb: float,
                            integral: bool, scale: float, deadline: float,
                            tour: Callable[[], object], accept: Callable[[object], None],
                            max_rounds: int = 1, heur_every: int = 1, heur_first: int = 3,
                            purge_every: int = 10, parent_basis: bool = False,
                            log: Callable[[str], None] | None = None) -> TreeResult:
    """Best bound first on ``workers`` forked processes; the arguments of
    :func:`sh_opt.tpp._bnb.branch_and_cut`, and

    Parameters
    ----------
    workers : int
        Worker processes (at least 2; the parent only dispatches).
    tour : callable
        In a worker: its incumbent as a picklable object (sent when it improves).
    accept : callable
        In the parent: offer a worker's incumbent object to the parent's incumbent.

    Returns
    -------
    TreeResult
        ``nodes``, ``lp_iterations``, ``warm_starts``: summed over the workers.
    """
    ctx = mp.get_context("fork")

    def make_tree(ub_of: Callable[[], float]) -> _Tree:
        return _Tree(m, h, incumbent=ub_of, offer=offer, search_from=search_from,
                     to_bound=to_bound, integral=integral, scale=scale, deadline=deadline,
                     max_rounds=max_rounds, heur_every=heur_every, heur_first=heur_first,
                     strong=0, purge_every=purge_every, parent_basis=parent_basis, log=log)

    procs, conns = [], []
    for _ in range(workers):
        here, there = ctx.Pipe()
        p = ctx.Process(target=_work, args=(there, make_tree, incumbent, tour), daemon=True)
        p.start()
        there.close()
        procs.append(p)
        conns.append(here)
    heap: list[tuple] = [(root_lb, 0, 0, {}, None, None)]  # bound, -depth, id, changes,
    counter = 1  # how, the parent's basis
    inflight: dict = {}
    idle = list(conns)
    stats: dict = {}
    t_log = time.perf_counter()
    try:
        while True:
            now = time.perf_counter()
            while now <= deadline and idle and heap:
                item = heapq.heappop(heap)
                if prunable_bound(item[0], incumbent(), integral):
                    continue
                c = idle.pop()
                bound, negd, nid, changes, how, basis = item
                c.send((bound, -negd, changes, how, basis, incumbent()))
                inflight[c] = item
            if not inflight or now > deadline + _GRACE_S:
                break
            timeout = max(0.0, deadline - now) + _GRACE_S if math.isfinite(deadline) else None
            for c in wait(list(inflight), timeout=timeout):
                try:
                    msg = c.recv()
                except EOFError as exc:
                    raise RuntimeError("a tree worker process ended unexpectedly") from exc
                if msg[0] == "error":
                    raise RuntimeError(f"a tree worker failed:\n{msg[1]}")
                _, kind, bound, kids, basis, found, wstats = msg
                item = inflight.pop(c)
                idle.append(c)
                stats[c] = wstats
                if found is not None:
                    accept(found)
                if kind == "open":  # out of time: the node stays open
                    heapq.heappush(heap, item)
                elif kind == "branch":
                    for changes, how in kids:
                        heapq.heappush(heap, (bound, item[1] - 1, counter, changes, how, basis))
                        counter += 1
            if log is not None and time.perf_counter() - t_log > 10:
                t_log = time.perf_counter()
                lo = min([b for b, *_ in heap] + [it[0] for it in inflight.values()],
                         default=math.nan)
                log(f"  tree x{workers}: nodes={sum(s[0] for s in stats.values())} "
                    f"open={len(heap)} global_lb={lo:.2f} ub={incumbent():.1f}")
    finally:
        for c in conns:
            try:
                c.send(None)
            except (BrokenPipeError, OSError):
                pass
        for p in procs:
            p.join(timeout=5.0)
            if p.is_alive():
                p.terminate()
                p.join()
        for c in conns:
            c.close()
    open_lbs = [it[0] for it in list(heap) + list(inflight.values())
                if not prunable_bound(it[0], incumbent(), integral)]
    lb, closed = tree_bound(open_lbs, incumbent(), root_lb)
    nodes = sum(s[0] for s in stats.values())
    return TreeResult(lb, nodes, closed, max((s[3] for s in stats.values()), default=0),
                      sum(s[1] for s in stats.values()), sum(s[2] for s in stats.values()))


def _work(conn, make_tree: Callable[[Callable[[], float]], _Tree],
          own: Callable[[], float], tour: Callable[[], object]) -> None:
    """A worker (in the forked process): process the nodes the parent sends until ``None``."""
    shared = [math.inf]
    tree = make_tree(lambda: min(own(), shared[0]))
    sent = own()
    try:
        while True:
            msg = conn.recv()
            if msg is None:
                break
            bound, depth, changes, how, saved, ub = msg
            shared[0] = min(shared[0], ub)
            out = tree.process(bound, depth, changes, how, saved)
            while out.kind == "again":  # cut off an integral subtour point, solve again
                out = tree.process(out.bound, depth, changes, None, None)
            found = None
            if own() < sent:
                sent = own()
                found = tour()
            conn.send(("ok", out.kind, out.bound, out.kids, out.basis, found,
                       (tree.nodes, tree.iters[0], tree.warm, tree.max_depth)))
    except BaseException:  # noqa: BLE001 - reported to the parent, which raises
        try:
            conn.send(("error", traceback.format_exc()))
        except (BrokenPipeError, OSError):
            pass
    finally:
        conn.close()
