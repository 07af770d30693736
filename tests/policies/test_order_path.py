"""Open-path local search on path length (``_order_kernels.improve_path``): checked against a
plain Python enumeration of every 2-opt and or-opt move, and against brute force on tiny
orders."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sh_opt.policies import _order_kernels as okern


def _length(order, start, cost) -> float:
    here, total = start, 0.0
    for j in order:
        total += cost[here, j]
        here = j
    return total


def _neighbours(order):
    """Every 2-opt (reverse a stretch) and or-opt (move 1-3 nodes, unreversed) neighbour."""
    m = len(order)
    for i in range(m - 1):
        for j in range(i + 1, m):
            yield order[:i] + order[i:j + 1][::-1] + order[j + 1:]
    for size in range(1, 4):
        for i in range(m - size + 1):
            seg, rest = order[i:i + size], order[:i] + order[i + size:]
            for k in range(len(rest) + 1):
                yield rest[:k] + seg + rest[k:]


def _instance(seed, n, asym):
    rng = np.random.default_rng(seed)
    xy = rng.random((n, 2)) * 100
    cost = np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1))
    if asym:
        cost = cost + rng.random((n, n)) * 20
        np.fill_diagonal(cost, 0.0)
    return np.ascontiguousarray(cost)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 12), asym=st.booleans())
def test_improve_path_is_a_local_optimum_no_worse_and_scored_right(seed, n, asym):
    """A permutation of the input, its length as returned, never longer than the input, and
    no 2-opt or or-opt move (enumerated here independently) shortens it."""
    cost = _instance(seed, n, asym)
    rng = np.random.default_rng(seed + 1)
    start = int(rng.integers(n))
    order = np.array([j for j in rng.permutation(n) if j != start], dtype=np.int64)
    out, length, moves = okern.improve_path(order, start, cost, 10_000)
    assert sorted(out.tolist()) == sorted(order.tolist())
    assert length == pytest.approx(_length(out.tolist(), start, cost), rel=1e-12)
    assert length <= _length(order.tolist(), start, cost) + 1e-9
    assert okern.path_length(out, start, cost) == pytest.approx(length, rel=1e-12)
    best = min((_length(nb, start, cost) for nb in _neighbours(out.tolist())), default=length)
    assert best >= length - 1e-9 * (1 + length)
    if moves == 0:
        assert out.tolist() == order.tolist()


def test_improve_path_finds_the_optimum_on_a_line_and_respects_the_move_limit():
    """Nodes on a line, start at one end, given in a scrambled order: the optimal open path
    is the sorted order (length 5); one move at most changes at most one stretch."""
    xs = np.arange(6, dtype=float)
    cost = np.ascontiguousarray(np.abs(xs[:, None] - xs[None]))
    order = np.array([3, 1, 5, 2, 4], dtype=np.int64)
    out, length, _ = okern.improve_path(order, 0, cost, 10_000)
    assert out.tolist() == [1, 2, 3, 4, 5] and length == pytest.approx(5.0)
    one, one_len, moves = okern.improve_path(order, 0, cost, 1)
    assert moves == 1 and one_len < _length(order.tolist(), 0, cost)
    same, _, none = okern.improve_path(order, 0, cost, 0)
    assert none == 0 and same.tolist() == order.tolist()


def test_improve_path_reaches_the_brute_force_optimum_on_small_random_orders():
    """On 5 nodes besides the start the local optimum is the optimum in most cases, and never
    below it (brute force over all 120 orders)."""
    hits = 0
    for seed in range(20):
        cost = _instance(seed, 6, False)
        order = np.arange(1, 6, dtype=np.int64)
        _, length, _ = okern.improve_path(order, 0, cost, 10_000)
        opt = min(_length(list(p), 0, cost) for p in itertools.permutations(range(1, 6)))
        assert length >= opt - 1e-9
        hits += length <= opt + 1e-9
    assert hits >= 15


@settings(max_examples=20, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(2, 14), kicks=st.integers(0, 30))
def test_kick_path_is_no_longer_than_the_local_search_and_still_a_local_optimum(seed, n, kicks):
    cost = _instance(seed, n, seed % 2 == 0)
    rng = np.random.default_rng(seed)
    order = rng.permutation(np.arange(1, n)).astype(np.int64)
    cuts = rng.integers(0, 1 << 30, (kicks, 3))
    local = okern.improve_path(order, 0, cost, 10_000)[1]
    out, length, accepted = okern.kick_path(order, 0, cost, cuts, 10_000)
    assert sorted(out.tolist()) == sorted(order.tolist())
    assert length == pytest.approx(_length(out.tolist(), 0, cost), rel=1e-12)
    assert length <= local + 1e-9 and 0 <= accepted <= kicks
    best = min((_length(nb, 0, cost) for nb in _neighbours(out.tolist())), default=length)
    assert best >= length - 1e-9 * (1 + length)
    again = okern.kick_path(order, 0, cost, cuts, 10_000)
    assert again[0].tolist() == out.tolist()


def test_kick_path_escapes_a_local_optimum_that_improve_path_keeps():
    """Over 30 random 12-node instances the kicks find a strictly shorter path at least once
    (the local search alone is not optimal there) and never a longer one."""
    shorter = 0
    for seed in range(30):
        cost = _instance(seed, 12, False)
        order = np.random.default_rng(seed).permutation(np.arange(1, 12)).astype(np.int64)
        local = okern.improve_path(order, 0, cost, 10_000)[1]
        kicked = okern.kick_path(order, 0, cost,
                                 np.random.default_rng(seed).integers(0, 99, (60, 3)), 10_000)[1]
        assert kicked <= local + 1e-9
        shorter += kicked < local - 1e-9
    assert shorter >= 1
