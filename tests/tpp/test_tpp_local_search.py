"""The TPP local search (``sh_opt.tpp._tour.improve_tpp``): repair, drop, add and swap moves.

Checked by exhaustion on small random capacitated and uncapacitated TPPs: the returned
costs are those of the returned route, and no single drop, add (at any position) or swap (at
any position) lowers the total cost; an infeasible start is repaired.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sh_opt.tpp import TPPInstance, distance_matrix
from sh_opt.tpp._tour import PurchaseTable, _best_swap, _repair, improve_tpp, route_length


def _random(rng: np.random.Generator, n: int, k: int, cap: bool):
    xy = rng.integers(0, 100, (n, 2))
    d = distance_matrix(xy, "floor")
    price = np.full((n, k), np.inf)
    qty = np.zeros((n, k), dtype=np.int64)
    for i in range(1, n):
        for p in range(k):
            if rng.random() < 0.6:
                price[i, p] = float(rng.integers(0, 30))
                qty[i, p] = int(rng.integers(1, 6)) if cap else 1
    for p in range(k):
        if qty[:, p].sum() == 0:
            price[1, p], qty[1, p] = 5.0, 3
    demand = np.array([max(1, int(qty[:, p].sum() * rng.uniform(0.2, 0.8))) if cap else 1
                       for p in range(k)])
    return d, price, qty, demand


def _total(route, d, table, closed):
    mask = np.zeros(len(d), bool)
    mask[route] = True
    return route_length(route, d, closed) + float(table.cost(mask[None, :])[0])


@pytest.mark.parametrize(("cap", "closed"), list(itertools.product([True, False], repeat=2)))
def test_result_is_a_local_optimum_of_drop_add_and_swap(cap, closed):
    """30 random 5-11 node TPPs: from every market, the search ends at a feasible route
    whose reported costs are its own and that no drop, add or swap (each at every position)
    improves by more than 1e-9 relative."""
    rng = np.random.default_rng(11 + 2 * cap + closed)
    for _ in range(30):
        n, k = int(rng.integers(5, 12)), int(rng.integers(1, 5))
        d, price, qty, demand = _random(rng, n, k, cap)
        table = PurchaseTable(price, qty, demand)
        route, rc, pc = improve_tpp(list(range(n)), d, table, closed)
        assert route[0] == 0 and len(set(route)) == len(route)
        assert rc == pytest.approx(route_length(route, d, closed))
        best = _total(route, d, table, closed)
        assert rc + pc == pytest.approx(best)
        tol = 1e-9 * abs(best) + 1e-9
        out = [v for v in range(1, n) if v not in route]
        neighbours = []
        for p in range(1, len(route)):
            rest = route[:p] + route[p + 1 :]
            neighbours.append(rest)
            for j in out:
                neighbours += [rest[:q] + [j] + rest[q:] for q in range(1, len(rest) + 1)]
        for j in out:
            neighbours += [route[:q] + [j] + route[q:] for q in range(1, len(route) + 1)]
        for cand in neighbours:
            assert _total(cand, d, table, closed) >= best - tol, (route, cand)


def test_swap_finds_the_exchange_that_neither_drop_nor_add_finds():
    """Hand-made: product 0 needs 2 units; the route visits the far market 1 (2 units);
    market 2 (2 units) is next to the depot. Dropping 1 alone is infeasible, adding 2 alone
    costs a detour, the swap 1 -> 2 is the optimum: _best_swap returns it exactly."""
    xy = np.array([[0, 0], [100, 0], [3, 4]])
    d = distance_matrix(xy, "floor")
    price = np.array([[np.inf], [1.0], [1.0]])
    qty = np.array([[0], [2], [2]])
    table = PurchaseTable(price, qty, np.array([2]))
    mask = np.array([True, True, False])
    sw = _best_swap([0, 1], mask, d, table, np.ones(3, bool), True, 200.0, np.inf)
    assert sw is not None
    total, p, j, after = sw
    assert (p, j, after) == (1, 2, 0)
    assert total == pytest.approx(10 + 2)
    route, rc, pc = improve_tpp([0, 1], d, table, True)
    assert route == [0, 2] and rc + pc == pytest.approx(12)


@pytest.mark.parametrize("closed", [True, False])
def test_an_infeasible_start_is_repaired(closed):
    """From the depot alone (which sells nothing) the search returns a feasible route; the
    repair alone already makes the visited set feasible."""
    rng = np.random.default_rng(5)
    for _ in range(20):
        n = int(rng.integers(5, 12))
        d, price, qty, demand = _random(rng, n, 3, True)
        table = PurchaseTable(price, qty, demand)
        mask = np.zeros(n, bool)
        mask[0] = True
        fixed = _repair([0], mask, d, table, np.ones(n, bool), closed, np.inf)
        assert mask[fixed].all() and mask.sum() == len(fixed)
        assert np.isfinite(table.cost(mask[None, :])[0])
        route, rc, pc = improve_tpp([0], d, table, closed)
        assert np.isfinite(pc) and route[0] == 0
        assert rc + pc == pytest.approx(_total(route, d, table, closed))


def test_tpp_instance_helpers_agree_with_the_table():
    """PurchaseTable's cost equals TPPInstance.purchase_cost on random visited sets."""
    rng = np.random.default_rng(2)
    d, price, qty, demand = _random(rng, 9, 4, True)
    t = TPPInstance("r", rng.integers(0, 100, (9, 2)).astype(float), 0, price, qty, demand,
                    "floor")
    table = PurchaseTable(price, qty, demand)
    for _ in range(30):
        mask = rng.random(9) < 0.7
        mask[0] = True
        want = table.cost(mask[None, :])[0]
        if np.isfinite(want):
            assert want == pytest.approx(t.purchase_cost([int(v) for v in np.flatnonzero(mask)]))


@pytest.mark.parametrize("cap", [True, False])
def test_purchase_table_equals_the_greedy(cap):
    """PurchaseTable's compiled loop gives the greedy purchase cost (TPPInstance.purchase_cost)
    on random visited sets, products that one market can supply alone and products that
    need several, and ``inf`` exactly where some demand cannot be met."""
    rng = np.random.default_rng(8 + cap)
    t_any = 0
    for _ in range(10):
        d, price, qty, demand = _random(rng, 12, 6, cap)
        if cap:  # make some products single-market: demand 1
            demand[: 3] = 1
        t = TPPInstance("r", rng.integers(0, 100, (12, 2)).astype(float), 0, price, qty,
                        demand, "floor")
        table = PurchaseTable(price, qty, demand)
        u = np.minimum(qty, demand[None, :])
        single = np.all((u >= demand[None, :]) | (qty == 0), axis=0)
        t_any += int(single.any()) + int((~single).any())
        masks = rng.random((40, 12)) < 0.5
        masks[:, 0] = True
        got = table.cost(masks)
        for mask, value in zip(masks, got, strict=True):
            nodes = [int(v) for v in np.flatnonzero(mask)]
            have = qty[nodes].sum(axis=0)
            if np.any(have < demand):
                assert value == np.inf
            else:
                assert value == pytest.approx(t.purchase_cost(nodes))
    assert t_any >= 10 + (10 if cap else 0)
