"""TPP branch-and-cut: hand-computed optima, brute force, published TPPLIB optima, time limits."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from sh_opt.tpp import SolveStatus, TPPInstance, read_tpp, solve

DATA = Path(__file__).parent / "data" / "tpp"
from _paths import TPPLIB as SHARED  # noqa: E402


@pytest.mark.parametrize(
    ("name", "open_path", "objective", "routing", "tour"),
    [
        # closed: depot -> 3 -> depot (6 + 6), buy p1 at 2 and p2 at 3 = 17
        ("tiny", False, 17, 12, (0, 2)),
        # open: depot -> 3 (6) + 5 = 11
        ("tiny", True, 11, 6, (0, 2)),
        # capacitated: p1 needs 3 units: markets 2 (2 at 1) and 4 (1 at 2), p2 at 0 in 4
        ("tiny_cap", False, 20, 16, None),
        ("tiny_cap", True, 13, 9, (0, 1, 3)),
    ],
)
def test_hand_computed_optimum(name, open_path, objective, routing, tour):
    """The 4-node files solve to their hand-computed optima (see the comments)."""
    res = solve(read_tpp(DATA / f"{name}.tpp"), open_path=open_path)
    assert res.status == SolveStatus.OPTIMAL
    assert res.cost == objective and res.lower_bound == objective
    assert res.routing_cost == routing and res.gap == 0
    if tour is not None:
        assert res.tour == tour


def _random_tpp(rng: np.random.Generator, n: int, k: int, cap: bool) -> TPPInstance:
    xy = rng.integers(0, 60, (n, 2)).astype(float)
    price = np.full((n, k), np.inf)
    qty = np.zeros((n, k), dtype=np.int64)
    for i in range(1, n):
        for p in range(k):
            if rng.random() < 0.6:
                price[i, p] = float(rng.integers(0, 12))
                qty[i, p] = int(rng.integers(1, 5)) if cap else 1
    for p in range(k):  # make every product offered somewhere
        if qty[:, p].sum() == 0:
            i = int(rng.integers(1, n))
            price[i, p], qty[i, p] = 3.0, 2 if cap else 1
    demand = np.array(
        [max(1, int(qty[:, p].sum() * rng.uniform(0.3, 0.9))) if cap else 1 for p in range(k)]
    )
    return TPPInstance("rnd", xy, 0, price, qty, demand, "floor")


def _brute_force(t: TPPInstance, open_path: bool) -> float:
    best = math.inf
    markets = range(1, t.n_nodes)
    for r in range(1, t.n_nodes):
        for subset in itertools.combinations(markets, r):
            try:
                buy = t.purchase_cost(subset)
            except ValueError:
                continue
            for perm in itertools.permutations(subset):
                best = min(best, buy + t.tour_cost((0, *perm), closed=not open_path))
    return best


def test_greedy_purchase_equals_the_purchase_lp_optimum():
    """The brute force below prices subsets with the greedy rule; check the rule itself against
    scipy's LP ``min p.z, sum z = d, 0 <= z <= q`` (integral here) on 60 random Class 4 subsets,
    price ties and zero prices included."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(12)
    for _ in range(60):
        t = _random_tpp(rng, int(rng.integers(3, 8)), int(rng.integers(1, 4)), True)
        subset = [v for v in range(1, t.n_nodes) if rng.random() < 0.7]
        lp, feasible = 0.0, True
        for p in range(t.n_products):
            idx = [i for i in subset if t.quantity[i, p] > 0]
            if t.quantity[idx, p].sum() < t.demand[p]:
                feasible = False
                break
            res = linprog(t.price[idx, p], A_eq=np.ones((1, len(idx))), b_eq=[t.demand[p]],
                          bounds=[(0, q) for q in t.quantity[idx, p]], method="highs")
            lp += res.fun
        if not feasible:
            with pytest.raises(ValueError, match="unbought"):
                t.purchase_cost(subset)
            continue
        assert t.purchase_cost(subset) == pytest.approx(lp, abs=1e-9)
        assert sum(u for (_, p), u in t.purchases(subset).items() if p == 0) == t.demand[0]


@pytest.mark.parametrize("cap", [False, True])
@pytest.mark.parametrize("open_path", [False, True])
def test_branch_and_cut_matches_brute_force(cap, open_path):
    """On 12 random 5-7 node instances (floor distances, non-metric) B&C = full enumeration."""
    rng = np.random.default_rng(7 + 2 * cap + open_path)
    for _ in range(12):
        t = _random_tpp(rng, int(rng.integers(5, 8)), int(rng.integers(1, 5)), cap)
        res = solve(t, open_path=open_path)
        assert res.status == SolveStatus.OPTIMAL
        assert res.cost == pytest.approx(_brute_force(t, open_path))
        assert res.cost == pytest.approx(
            t.tour_cost(res.tour, closed=not open_path) + t.purchase_cost(res.tour)
        )


# published optimum (Baseline_*.csv), all below a few seconds here
PUBLISHED = [
    ("EEuclideo.50.50.1", 1856),
    ("EEuclideo.50.50.2", 1070),
    ("EEuclideo.50.50.4", 1394),
    ("EEuclideo.50.50.5", 1536),
    ("CapEuclideo.50.50.1.1", 46794),
    ("CapEuclideo.50.50.5.1", 17980),
    ("CapEuclideo.50.50.95.2", 1758),
    ("CapEuclideo.50.50.99.2", 1305),
]


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
@pytest.mark.parametrize(("name", "opt"), PUBLISHED, ids=[p[0] for p in PUBLISHED])
def test_published_optimum_is_reproduced(name, opt):
    """Our proven optimum equals TPPLIB's OPT under truncated Euclidean distances."""
    t = read_tpp(SHARED / f"{name}.tpp")
    res = solve(t)
    assert res.status == SolveStatus.OPTIMAL
    assert res.cost == opt and res.lower_bound == opt
    assert res.tour[0] == 0 and len(set(res.tour)) == len(res.tour)
    assert res.cost == t.tour_cost(res.tour) + t.purchase_cost(res.tour)


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_nint_distances_change_the_optimum():
    """EEuclideo.50.50.2 under TSPLIB nint rounding: 1073 (floor gives the published 1070)."""
    res = solve(read_tpp(SHARED / "EEuclideo.50.50.2.tpp", distance="nint"))
    assert res.status == SolveStatus.OPTIMAL and res.cost == 1073


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_time_limit_returns_a_feasible_tour_and_a_valid_bound():
    """EEuclideo.50.50.3 (OPT 1553) stopped after 0.5 s: lower bound <= 1553 <= objective."""
    t = read_tpp(SHARED / "EEuclideo.50.50.3.tpp")
    res = solve(t, time_limit=0.5)
    assert res.status in (SolveStatus.TIME_LIMIT, SolveStatus.OPTIMAL)
    assert res.lower_bound <= 1553 <= res.cost
    assert res.cost == t.tour_cost(res.tour) + t.purchase_cost(res.tour)
    assert 0 <= res.gap < 1


def test_bad_time_limit_is_rejected():
    """A non-positive time limit is a ValueError naming the value."""
    with pytest.raises(ValueError, match="time_limit=0 not understood"):
        solve(read_tpp(DATA / "tiny.tpp"), time_limit=0)


def test_no_demand_gives_the_empty_tour():
    """With every demand 0 the depot alone is optimal at cost 0."""
    t = read_tpp(DATA / "tiny.tpp")
    t0 = TPPInstance("z", t.coords.copy(), 0, t.price.copy(), t.quantity.copy(),
                     np.zeros(2, dtype=np.int64))
    res = solve(t0)
    assert res.tour == (0,) and res.cost == 0 and res.status == SolveStatus.OPTIMAL


def test_time_limit_before_any_lp_still_gives_a_finite_bound():
    """Stopped after 1 ms (before the first LP) on a 60-node instance, the bound is the cheapest
    purchase with every market open (routing >= 0), not -inf, and the JSON is strict."""
    import json

    from sh_opt.tpp import random_tpp

    t = random_tpp(60, 30, seed=4)
    res = solve(t, time_limit=1e-3)
    purchase_only = t.purchase_cost(range(t.n_nodes))
    assert res.status == SolveStatus.TIME_LIMIT
    assert res.lower_bound == purchase_only <= res.cost
    assert res.gap < 1
    json.dumps(res.to_dict(), allow_nan=False)


@pytest.mark.parametrize("closed", [True, False])
def test_incumbent_route_is_a_local_optimum_of_single_node_moves(closed):
    """improve_route visits every node once from nodes[0], and no move of one node to another
    position shortens it (checked by trying every move), on 20 random 3-12 node floor maps."""
    from sh_opt.tpp import distance_matrix
    from sh_opt.tpp._tour import improve_route, route_length

    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(3, 13))
        d = distance_matrix(rng.integers(0, 100, (n, 2)), "floor")
        route = improve_route(list(range(n)), d, closed)
        assert route[0] == 0 and sorted(route) == list(range(n))
        length = route_length(route, d, closed)
        for i in range(1, n):
            rest = route[:i] + route[i + 1 :]
            for k in range(1, n):
                moved = rest[:k] + [route[i]] + rest[k:]
                assert route_length(moved, d, closed) >= length - 1e-9
