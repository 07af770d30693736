"""Our own branch-and-cut tree (``sh_opt.tpp._bnb``): brute force, HiGHS's MILP, limits."""

from __future__ import annotations

import math
import time

import numpy as np
import pytest
from test_tpp_solver import SHARED, _brute_force, _random_tpp

from sh_opt.tpp import SolveStatus, read_tpp, solve
from sh_opt.tpp._milp import solve_arrays


def _raw(t, open_path, **kw):
    return solve_arrays(t.dist, t.depot, t.price, t.quantity, t.demand, open_path=open_path,
                        integral=True, **kw)


def _assert_proven(t, open_path, r, best):
    """``r`` is proven optimal at cost ``best``, and its route really costs that."""
    assert r.status == "OPTIMAL"
    assert r.routing_cost + r.purchase_cost == pytest.approx(best)
    assert t.tour_cost(r.route, closed=not open_path) + t.purchase_cost(r.route) == \
        pytest.approx(best)


@pytest.mark.parametrize("cap", [False, True])
def test_tree_alone_finds_the_brute_force_optimum(cap):
    """No local search and one root round: the tree must find the optimal tour itself (at
    an integral LP point) and prove it; on 16 random 5-8 node instances, closed and open,
    it equals full enumeration, and it branched on some of them."""
    rng = np.random.default_rng(11 + cap)
    branched = 0
    for i in range(16):
        t = _random_tpp(rng, int(rng.integers(5, 9)), int(rng.integers(1, 5)), cap)
        open_path = bool(i % 2)
        r = _raw(t, open_path, max_root_rounds=1, local_search=False)
        assert r.status == "OPTIMAL"
        assert r.routing_cost + r.purchase_cost == pytest.approx(_brute_force(t, open_path))
        assert r.lower_bound == pytest.approx(r.routing_cost + r.purchase_cost)
        # the returned route really costs that
        assert t.tour_cost(r.route, closed=not open_path) + t.purchase_cost(r.route) == \
            pytest.approx(r.routing_cost + r.purchase_cost)
        branched += r.iterations > 1
    assert branched >= 2


def test_tree_equals_the_highs_milp_on_larger_instances():
    """On 16 random 10-22 node instances (capacitated or not, closed or open) our tree and
    HiGHS's MILP (``tree="highs"``) prove the same optimum, with and without local search."""
    rng = np.random.default_rng(23)
    nodes = 0
    for i in range(16):
        t = _random_tpp(rng, int(rng.integers(10, 23)), int(rng.integers(2, 6)), bool(i % 2))
        open_path = i % 3 == 0
        ref = _raw(t, open_path, tree="highs")
        assert ref.status == "OPTIMAL"
        for ls in (True, False):
            r = _raw(t, open_path, max_root_rounds=2, local_search=ls)
            assert r.status == "OPTIMAL"
            assert r.routing_cost + r.purchase_cost == pytest.approx(
                ref.routing_cost + ref.purchase_cost)
            nodes += r.iterations
    assert nodes > 2 * 16  # the tree did real work, not only the root


def test_tree_options_agree_and_a_bad_one_is_refused():
    """``auto`` (default), ``ours`` and ``highs`` prove the same optimum; ``auto`` is our
    tree on small instances (it branches: more than one node on this one)."""
    t = _random_tpp(np.random.default_rng(5), 7, 3, True)
    a, b, c = solve(t), solve(t, tree="ours"), solve(t, tree="highs")
    assert a.status == b.status == c.status == SolveStatus.OPTIMAL
    assert a.cost == pytest.approx(b.cost) == pytest.approx(c.cost)
    ra = _raw(t, False, max_root_rounds=1, local_search=False)
    rb = _raw(t, False, max_root_rounds=1, local_search=False, tree="ours")
    assert ra.iterations == rb.iterations
    with pytest.raises(ValueError, match="tree='nope' not understood"):
        solve(t, tree="nope")


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_tree_time_limit_gives_a_valid_bound():
    """Stopped inside the tree (1.5 s, after a two-round root, on a 50x50 file), the
    result is a feasible tour with a bound at most the published optimum, within the
    limit."""
    t = read_tpp(SHARED / "CapEuclideo.50.50.9.1.tpp")  # published OPT 3650
    t0 = time.perf_counter()
    r = _raw(t, False, time_limit=1.5, max_root_rounds=2)
    wall = time.perf_counter() - t0
    assert wall < 1.5 + 1.0
    # not earlier either: HiGHS's time_limit counts the object's cumulative run time, so a
    # bare "seconds left" stopped the node LPs at 1.2 s (set_time_limit fixes that)
    assert r.status == "OPTIMAL" or wall > 1.5 - 0.1
    assert math.isfinite(r.routing_cost + r.purchase_cost)
    assert r.lower_bound <= 3650 <= r.routing_cost + r.purchase_cost
    assert t.tour_cost(r.route) + t.purchase_cost(r.route) == pytest.approx(
        r.routing_cost + r.purchase_cost)


def test_set_time_limit_counts_from_now():
    """``set_time_limit`` adds the seconds to HiGHS's cumulative run time (the clock that
    HiGHS compares ``time_limit`` with)."""
    from sh_opt.tpp._formulation import new_highs, set_time_limit

    h = new_highs()
    h.setOptionValue("output_flag", False)
    n = 60
    rng = np.random.default_rng(0)
    h.addCols(n, rng.random(n), np.zeros(n), np.ones(n), 0, np.zeros(1, np.int32),
              np.zeros(0, np.int32), np.zeros(0))
    h.run()
    spent = h.getRunTime()
    assert spent > 0
    set_time_limit(h, 2.0)
    assert h.getOptionValue("time_limit")[1] == pytest.approx(spent + 2.0)


def test_tree_with_a_purge_at_every_node_stays_exact(monkeypatch):
    """The slack-row purge (on above 60 nodes) deletes cuts that may be found again; with a
    purge at every node, the tree still equals brute force on 12 random 5-8 node TPPs (no
    local search, one root round, so the tree does the work)."""
    import sh_opt.tpp._milp as milp

    real = milp.branch_and_cut
    purged = []

    def every_node(*args, **kw):
        kw["purge_every"] = 1
        m = args[0]
        before = m.purge_slack

        def spy(*a, **k):
            n = before(*a, **k)
            purged.append(n)
            return n

        m.purge_slack = spy
        return real(*args, **kw)

    monkeypatch.setattr(milp, "branch_and_cut", every_node)
    rng = np.random.default_rng(31)
    for i in range(12):
        t = _random_tpp(rng, int(rng.integers(5, 9)), int(rng.integers(1, 5)), bool(i % 2))
        open_path = i % 3 == 0
        r = _raw(t, open_path, max_root_rounds=1, local_search=False, tree="ours")
        assert r.status == "OPTIMAL"
        assert r.routing_cost + r.purchase_cost == pytest.approx(_brute_force(t, open_path))
    assert sum(purged) > 0  # rows really were deleted along the way


def test_cli_tree_option_gives_the_same_optimum(capsys):
    """``sh-opt tpp solve --tree ours / highs / auto`` all prove tiny_cap's 20; a bad value
    is a usage error (exit 2, the option named on stderr)."""
    import json
    from pathlib import Path

    from sh_opt.cli import main

    tiny = Path(__file__).parents[1] / "data" / "tpp" / "tiny_cap.tpp"
    for tree in ("ours", "highs", "auto"):
        assert main(["tpp", "solve", "--json", "--tree", tree, str(tiny)]) == 0
        row = json.loads(capsys.readouterr().out)
        assert row["cost"] == 20 and row["status"] == "optimal"
    try:
        code = main(["tpp", "solve", "--tree", "nope", str(tiny)])
    except SystemExit as exc:
        code = exc.code
    assert code == 2
    assert "--tree" in capsys.readouterr().err


@pytest.mark.parametrize("cap", [False, True])
def test_the_hard_gap_rule_path_finds_the_brute_force_optimum(cap, monkeypatch):
    """The path of the hard-gap rule (``tree="auto"`` above ``AUTO_TREE_MAX_NODES`` nodes
    with a root gap above ``HARD_GAP``: a second root loop with ``pconn`` rows, then our
    tree best bound first with a local search at every node), forced on small instances by
    lowering both thresholds: without local search and with one root round, so the tree
    must find and prove the optimum itself, it equals full enumeration on 12 random 5-8 node
    instances (closed and open), with 1 and with ``HARD_ROUNDS`` separation rounds per node;
    with the threshold out of reach the rule never fires."""
    from sh_opt.tpp import _milp

    monkeypatch.setattr(_milp, "AUTO_TREE_MAX_NODES", 4)
    monkeypatch.setattr(_milp, "HARD_GAP", 0.0)
    monkeypatch.delenv("SH_OPT_TPP_HARD_GAP", raising=False)
    rng = np.random.default_rng(31 + cap)
    fired = branched = 0
    for i in range(12):
        t = _random_tpp(rng, int(rng.integers(5, 9)), int(rng.integers(1, 5)), cap)
        open_path = bool(i % 2)
        best = _brute_force(t, open_path)
        for rounds in (1, _milp.HARD_ROUNDS):  # the tree's rounds per node: 1 branches more
            monkeypatch.setattr(_milp, "HARD_ROUNDS", rounds)
            r = _raw(t, open_path, max_root_rounds=1, local_search=False)
            _assert_proven(t, open_path, r, best)
            fired += r.hard_gap
            branched += r.hard_gap and r.iterations > 1
        with monkeypatch.context() as mp:
            mp.setattr(_milp, "HARD_GAP", math.inf)
            q = _raw(t, open_path, max_root_rounds=1, local_search=False)
        assert not q.hard_gap and q.status == "OPTIMAL"
        assert q.routing_cost + q.purchase_cost == pytest.approx(best)
    assert fired >= 12 and branched >= 2


def test_tree_from_the_parents_stored_basis_stays_exact(monkeypatch):
    """``parent_basis=True`` with best bound first (every node but the root is taken from
    the queue) and a purge at every node (so stored bases meet deleted and added rows): on
    16 random 8-12 node TPPs (no local search, one root round, so the tree does the work)
    the tree proves the optimum of HiGHS's MILP, and every node but the root was re-solved
    from its parent's stored basis."""
    import sh_opt.tpp._milp as milp

    real = milp.branch_and_cut
    results = []

    def warm(*args, **kw):
        kw.update(parent_basis=True, dive_first=False, purge_every=1)
        res = real(*args, **kw)
        results.append(res)
        return res

    rng = np.random.default_rng(37)
    cases = []
    for i in range(16):
        t = _random_tpp(rng, int(rng.integers(8, 13)), int(rng.integers(1, 5)), bool(i % 2))
        ref = _raw(t, i % 3 == 0, tree="highs")
        assert ref.status == "OPTIMAL"
        cases.append((t, i % 3 == 0, ref.routing_cost + ref.purchase_cost))
    monkeypatch.setattr(milp, "branch_and_cut", warm)
    for t, open_path, best in cases:
        r = _raw(t, open_path, max_root_rounds=1, local_search=False, tree="ours")
        assert r.status == "OPTIMAL"
        assert r.routing_cost + r.purchase_cost == pytest.approx(best)
    # every node but the root restored its parent's basis, although the purge at every node
    # deleted rows that were tight in it (they are put back from their keys)
    assert sum(res.nodes > 1 for res in results) >= 5
    assert all(res.warm_starts == res.nodes - 1 for res in results)
    assert sum(res.lp_iterations for res in results) > 0


@pytest.mark.parametrize("cap", [False, True])
def test_the_small_gap_rule_path_finds_the_brute_force_optimum(cap, monkeypatch):
    """The path of the small-gap rule (``tree="auto"`` above ``AUTO_TREE_MAX_NODES`` nodes
    with a root gap below ``SMALL_GAP``: our tree with dives after a root loop written for
    HiGHS's MILP), forced on small instances (an infinite threshold): without
    local search and with one root round it equals full enumeration on 24 random 5-8 node
    instances (closed and open; it fires wherever the root does not prove the optimum);
    with the threshold 0 it never fires (HiGHS's MILP)."""
    from sh_opt.tpp import _milp

    monkeypatch.setattr(_milp, "AUTO_TREE_MAX_NODES", 4)
    monkeypatch.setattr(_milp, "SMALL_GAP", math.inf)
    monkeypatch.setattr(_milp, "HARD_GAP", math.inf)
    monkeypatch.delenv("SH_OPT_TPP_SMALL_GAP", raising=False)
    monkeypatch.delenv("SH_OPT_TPP_HARD_GAP", raising=False)
    rng = np.random.default_rng(41 + cap)
    fired = branched = 0
    for i in range(24):
        t = _random_tpp(rng, int(rng.integers(5, 9)), int(rng.integers(1, 5)), cap)
        open_path = bool(i % 2)
        best = _brute_force(t, open_path)
        r = _raw(t, open_path, max_root_rounds=1, local_search=False)
        assert not r.hard_gap
        _assert_proven(t, open_path, r, best)
        fired += r.small_gap
        branched += r.small_gap and r.iterations > 1
        with monkeypatch.context() as mp:
            mp.setattr(_milp, "SMALL_GAP", 0.0)
            q = _raw(t, open_path, max_root_rounds=1, local_search=False)
        assert not q.small_gap and q.status == "OPTIMAL"
        assert q.routing_cost + q.purchase_cost == pytest.approx(best)
    assert fired >= 12 and branched >= 2
