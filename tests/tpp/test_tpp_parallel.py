"""The hard-gap tree on several processes (``sh_opt.tpp._parallel``) and the kicks before it:
exact against brute force, the worker count rules, a failing worker, the kicks' contract."""

from __future__ import annotations

import math
import multiprocessing as mp

import numpy as np
import pytest
from test_tpp_solver import _brute_force, _random_tpp
from test_tpp_tree import _assert_proven, _raw

from sh_opt.tpp import _milp, _parallel
from sh_opt.tpp._tour import PurchaseTable, improve_tpp, kick_search, route_length


@pytest.fixture
def hard_rule(monkeypatch):
    """The hard-gap rule forced on small instances, one separation round per node (so that
    the tree branches), and the single-thread guard of ``tree_workers`` lifted (pytest may
    run helper threads; the workers fork from the main thread either way)."""
    monkeypatch.setattr(_milp, "AUTO_TREE_MAX_NODES", 4)
    monkeypatch.setattr(_milp, "HARD_GAP", 0.0)
    monkeypatch.setattr(_milp, "HARD_ROUNDS", 1)
    monkeypatch.delenv("SH_OPT_TPP_HARD_GAP", raising=False)
    monkeypatch.delenv("SH_OPT_TPP_WORKERS", raising=False)
    monkeypatch.setattr(_parallel.threading, "active_count", lambda: 1)


@pytest.mark.parametrize("cap", [False, True])
def test_the_parallel_hard_gap_tree_finds_the_brute_force_optimum(cap, hard_rule):
    """Two worker processes, no local search, one root round: the tree must find and prove
    the optimum itself; equal to full enumeration on 14 random 6-9 node instances, closed
    and open, and the parallel tree did run (and branched on some)."""
    rng = np.random.default_rng(71 + cap)
    ran = branched = 0
    for i in range(14):
        t = _random_tpp(rng, int(rng.integers(6, 10)), int(rng.integers(2, 6)), cap)
        open_path = bool(i % 2)
        best = _brute_force(t, open_path)
        r = _raw(t, open_path, max_root_rounds=1, local_search=False, workers=2)
        _assert_proven(t, open_path, r, best)
        assert r.lower_bound == pytest.approx(best)
        ran += r.hard_gap and r.tree_workers == 2
        branched += r.hard_gap and r.tree_workers == 2 and r.iterations > 1
    assert ran >= 10 and branched >= 3


def test_with_local_search_the_parallel_tree_agrees_with_the_serial_one(hard_rule):
    """The same optimum with 1 and 2 workers (kicks and local search on)."""
    rng = np.random.default_rng(5)
    for i in range(6):
        t = _random_tpp(rng, int(rng.integers(6, 9)), 3, bool(i % 2))
        one = _raw(t, False, max_root_rounds=1, workers=1)
        two = _raw(t, False, max_root_rounds=1, workers=2)
        assert one.status == two.status == "OPTIMAL"
        assert one.routing_cost + one.purchase_cost == \
            pytest.approx(two.routing_cost + two.purchase_cost)
        assert one.tree_workers == 1


def test_a_failing_worker_is_an_error_in_the_parent(hard_rule, monkeypatch):
    """An exception in a worker reaches the caller as a RuntimeError with its traceback,
    and no worker process is left behind."""
    from sh_opt.tpp import _bnb

    def boom(*_a, **_k):
        raise ValueError("worker boom")

    monkeypatch.setattr(_bnb._Tree, "process", boom)
    rng = np.random.default_rng(3)
    t = _random_tpp(rng, 7, 3, True)
    with pytest.raises(RuntimeError, match="worker boom"):
        _raw(t, False, max_root_rounds=1, local_search=False, workers=2)
    assert not mp.active_children()


def test_tree_workers_rules(monkeypatch):
    """1 when asked for 1, or where forking is unsafe (another thread running, a daemonic
    process); the environment variable when nothing is asked; at most 2 by default."""
    monkeypatch.setattr(_parallel.threading, "active_count", lambda: 1)
    monkeypatch.delenv("SH_OPT_TPP_WORKERS", raising=False)
    assert _parallel.tree_workers(1) == 1
    assert _parallel.tree_workers(3) == 3
    assert 1 <= _parallel.tree_workers() <= 2
    monkeypatch.setenv("SH_OPT_TPP_WORKERS", "1")
    assert _parallel.tree_workers() == 1
    monkeypatch.setenv("SH_OPT_TPP_WORKERS", "2")
    assert _parallel.tree_workers() == 2
    monkeypatch.setattr(_parallel.threading, "active_count", lambda: 2)
    assert _parallel.tree_workers(2) == 1
    monkeypatch.setattr(_parallel.threading, "active_count", lambda: 1)
    monkeypatch.setattr(mp.current_process(), "daemon", True, raising=False)
    assert _parallel.tree_workers(2) == 1


def test_kick_search_never_worsens_and_is_deterministic():
    """The kicks return the start when nothing is cheaper, never a dearer tour, a feasible
    tour whose costs are its own, and the same tour for the same seed."""
    rng = np.random.default_rng(11)
    for i in range(8):
        t = _random_tpp(rng, int(rng.integers(6, 10)), 3, bool(i % 2))
        closed = True
        table = PurchaseTable(t.price, t.quantity, t.demand)
        start, rc0, pc0 = improve_tpp([t.depot] + [v for v in range(t.n_nodes) if v != t.depot],
                                      t.dist, table, closed)
        w = np.full(t.n_nodes, 0.5)
        a = kick_search(start, t.dist, table, closed, weights=w, kicks=30, seed=1)
        b = kick_search(start, t.dist, table, closed, weights=w, kicks=30, seed=1)
        assert a == b
        route, rc, pc = a
        assert route[0] == t.depot and len(set(route)) == len(route)
        assert rc + pc <= rc0 + pc0 + 1e-9
        assert rc == pytest.approx(route_length(route, t.dist, closed))
        assert pc == pytest.approx(t.purchase_cost(route))
        assert math.isfinite(pc)
        assert rc + pc >= _brute_force(t, False) - 1e-9


def test_every_node_of_the_parallel_tree_starts_from_its_parents_basis(hard_rule, monkeypatch):
    """The basis travels with each child to whichever worker gets it, and that worker puts
    back the tight rows its pool lacks: every node but the root is a warm start (with the
    per-worker cache of before, a child given to the other worker started cold)."""
    real = _milp.branch_and_cut_parallel
    results = []

    def spy(*args, **kw):
        res = real(*args, **kw)
        results.append(res)
        return res

    monkeypatch.setattr(_milp, "branch_and_cut_parallel", spy)
    rng = np.random.default_rng(71)
    for i in range(14):
        t = _random_tpp(rng, int(rng.integers(6, 10)), int(rng.integers(2, 6)), False)
        r = _raw(t, bool(i % 2), max_root_rounds=1, local_search=False, workers=2)
        assert r.status == "OPTIMAL"
    branched = [res for res in results if res.nodes > 1]
    assert len(branched) >= 3
    assert all(res.warm_starts == res.nodes - 1 for res in branched)
