"""The compiled kernels of the TPP solver (``sh_opt.tpp._kernels``) against independent code:
scipy's maximum flow and brute-force minimum cuts, and the greedy purchase of the model."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from scipy.sparse import csr_matrix
from scipy.sparse.csgraph import maximum_flow

from sh_opt.tpp._kernels import min_cut, purchase_costs
from sh_opt.tpp._tour import PurchaseTable
from sh_opt.tpp.model import greedy_purchase

_SCALE = 10**6


def _random_graph(rng, n, directed_sink):
    cap = np.zeros((n, n))
    for i, j in itertools.combinations(range(n), 2):
        if rng.random() < 0.4:
            cap[i, j] = cap[j, i] = rng.choice([rng.random(), 0.5, 1.0, rng.integers(1, 3)])
    if directed_sink:  # a super-sink n - 1 fed by directed arcs only
        cap[n - 1, :] = 0.0
        cap[:, n - 1] = 0.0
        src = rng.random(n - 1) < 0.3
        cap[: n - 1, n - 1][src] = 4.0
    return cap


def _cut_value(cap, side):
    return float(cap[~side][:, side].sum())


@pytest.mark.parametrize("directed_sink", [False, True])
def test_min_cut_is_the_maximum_flow_and_the_smallest_minimum_cut(directed_sink):
    """On random graphs of 2-9 nodes the flow equals scipy's maximum flow (integer-scaled
    capacities), the sink side's cut capacity equals the flow, and by enumeration of every
    node set no cut is smaller and no minimum cut has a smaller sink side."""
    rng = np.random.default_rng(5 + directed_sink)
    checked = 0
    for _ in range(120):
        n = int(rng.integers(2, 10))
        cap = _random_graph(rng, n, directed_sink)
        s, t = 0, n - 1
        flow, side = min_cut(cap, s, t)
        scaled = np.rint(cap * _SCALE).astype(np.int32)
        want = maximum_flow(csr_matrix(scaled), s, t, method="dinic").flow_value / _SCALE
        assert flow == pytest.approx(want, abs=1e-5)
        assert side[t] and not side[s]
        assert _cut_value(cap, side) == pytest.approx(flow, abs=1e-9)
        others = [v for v in range(n) if v not in (s, t)]
        for r in range(len(others) + 1):
            for extra in itertools.combinations(others, r):
                t_mask = np.zeros(n, bool)
                t_mask[t] = True
                t_mask[list(extra)] = True
                value = _cut_value(cap, t_mask)
                assert value >= flow - 1e-9
                if value <= flow + 1e-12:  # a minimum cut: its sink side contains ours
                    assert np.all(t_mask[side])
        checked += 1
    assert checked == 120


def test_min_cut_stops_at_the_threshold():
    """``stop_at``: the returned value reaches the threshold and never exceeds the maximum."""
    rng = np.random.default_rng(11)
    for _ in range(50):
        n = int(rng.integers(3, 9))
        cap = _random_graph(rng, n, False)
        full, _ = min_cut(cap, 0, n - 1)
        part, _ = min_cut(cap, 0, n - 1, stop_at=full / 2)
        assert full / 2 - 1e-12 <= part <= full + 1e-9


def test_purchase_costs_equal_the_greedy_purchase():
    """Random capacitated offers (some products unoffered at some markets, some sets unable to
    supply): the kernel's cost equals ``greedy_purchase`` and is ``inf`` exactly where it fails."""
    rng = np.random.default_rng(3)
    for _ in range(30):
        n, k = int(rng.integers(2, 9)), int(rng.integers(1, 6))
        qty = rng.integers(0, 5, (n, k)) * (rng.random((n, k)) < 0.7)
        qty[0] = 0
        price = np.where(qty > 0, rng.integers(1, 20, (n, k)).astype(float), np.inf)
        demand = rng.integers(1, 6, k)
        table = PurchaseTable(price, qty, demand)
        masks = rng.random((25, n)) < 0.6
        got = purchase_costs(masks, table.order, table.u, table.p, table.d)
        for mask, value in zip(masks, got, strict=True):
            nodes = [int(v) for v in np.flatnonzero(mask)]
            plan, unmet = greedy_purchase(price, qty, demand, nodes)
            assert bool(unmet) == bool(np.any(qty[nodes].sum(axis=0) < demand))
            if unmet:
                assert value == np.inf
            else:
                assert value == pytest.approx(sum(price[i, j] * u for (i, j), u in plan.items()))
