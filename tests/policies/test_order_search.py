"""Order local search on the open-loop cost (``_order_kernels.improve_order``) and the skip
cost of an a-priori order (``_order_kernels.skip_cost``, ``improve_skip``, ``_order_skip``):
each checked against an independent implementation (the anytime kernel; a hunt replayed with
``Belief.observe_mask``; enumeration of every arrangement)."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from conftest import paper_rule, random_instance
from hypothesis import given, settings
from hypothesis import strategies as st

from sh_opt import Instance
from sh_opt.belief import Belief, outcome_distribution
from sh_opt.hunt import found_masks
from sh_opt.policies import _anytime_kernels as akern
from sh_opt.policies import _order_kernels as okern
from sh_opt.policies import get
from sh_opt.policies._lookahead import BeliefView
from sh_opt.policies._order_skip import SkipOrder


def _after_start(inst):
    return Belief.prior(inst).observe_mask(inst.start, 0)


def _some_beliefs(inst, rng, n=4):
    """The belief after the start and a few reachable successors."""
    b = _after_start(inst)
    out = [b]
    for _ in range(n):
        cand = b.candidates
        if b.done or len(cand) < 2:
            break
        a = int(rng.choice(cand))
        outs = outcome_distribution(b, a)
        p, m = outs[int(rng.integers(len(outs)))]
        b = b.observe_mask(a, m)
        if not b.done:
            out.append(b)
    return out


# ---------------------------------------------------------------- open-loop order search
@settings(max_examples=25, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(4, 11), k=st.integers(1, 4),
       walls=st.booleans(), nn=st.sampled_from([0, 2, 5]))
def test_improve_order_is_a_permutation_no_worse_and_scored_right(seed, n, k, walls, nn):
    """The result visits every candidate once, costs what the anytime kernel says, and is
    never worse than the start."""
    inst = random_instance(n, k, seed, walls)
    rng = np.random.default_rng(seed)
    for b in _some_beliefs(inst, rng):
        view = BeliefView(b)
        start = rng.permutation(len(view.cand)).astype(np.int64)
        c0 = akern.open_loop_cost(start, *view.arrays())
        assert okern.order_cost(start, *view.arrays()) == pytest.approx(c0, rel=1e-9)
        out, c, moves, scans = okern.improve_order(start, *view.arrays(), 50, nn)
        assert sorted(out.tolist()) == list(range(len(view.cand)))
        assert c == pytest.approx(akern.open_loop_cost(out, *view.arrays()), rel=1e-9)
        assert c <= c0 * (1 + 1e-9)
        assert moves == 0 or c < c0
        assert 1 <= scans <= 50 or len(start) < 2


def test_improve_order_reaches_the_best_order_on_a_line():
    """Four nodes on a line, one object at the far end only: the best open-loop order walks
    straight there (cost 4); starting from the worst order the moves find it."""
    xy = {"s": (0, 0), "a": (1, 0), "b": (2, 0), "c": (3, 0), "d": (4, 0)}
    inst = Instance.from_coords(xy, {"o": {"d": 0.7, "a": 0.3}}, start="s")
    b = _after_start(inst)
    view = BeliefView(b)
    start = view.positions([inst.node_index[x] for x in "da"])
    out, c, _, _ = okern.improve_order(start, *view.arrays(), 10, 0)
    # a first: 1 + 0.7 * 3 = 3.1; d first: 4 + 0.3 * 3 = 4.9
    assert c == pytest.approx(3.1)
    assert view.cand[out].tolist() == [inst.node_index["a"], inst.node_index["d"]]


def test_full_neighbourhood_is_a_local_optimum_for_every_single_move():
    """After the full search no single insertion of one node elsewhere lowers the cost
    (brute force over all insertions, scored by the anytime kernel)."""
    inst = paper_rule(9, n_objects=4, seed=5)
    b = _after_start(inst)
    view = BeliefView(b)
    out, c, _, _ = okern.improve_order(np.arange(len(view.cand), dtype=np.int64),
                                       *view.arrays(), 100, 0)
    m = len(out)
    for i, j in itertools.product(range(m), range(m)):
        if i == j:
            continue
        rest = np.delete(out, i)
        cand = np.insert(rest, j, out[i])
        assert akern.open_loop_cost(cand, *view.arrays()) >= c * (1 - 1e-9)


# ---------------------------------------------------------------- skip cost
def _replay_skip(inst, belief, order, arr):
    """The cost of following ``order`` from ``belief`` against arrangement ``arr`` (placement
    per object), skipping every node that cannot show an unfound object, by the real belief
    update."""
    fm = found_masks(inst, arr)
    b = belief
    cost = 0.0
    for j in order:
        if b.done:
            break
        if b.p_any[j] <= 0:
            continue
        cost += float(inst.cost[b.node, j])
        b = b.observe_mask(int(j), fm.get(int(j), 0))
    assert b.done
    return cost


@pytest.mark.parametrize("seed", range(5))
def test_skip_cost_equals_replayed_hunts_sample_by_sample(seed):
    """One sample at a time, the kernel's cost is the replayed hunt's (independent code)."""
    inst = random_instance(9, 3, seed, walls=seed % 2 == 1)
    rng = np.random.default_rng(seed)
    sk = SkipOrder(inst)
    for b in _some_beliefs(inst, rng, 3):
        order = rng.permutation(b.candidates).astype(np.int64)
        u = rng.random((5, inst.n_objects))
        col, truepl = sk.samples(b, u)
        for s in range(len(u)):
            arr = [0] * inst.n_objects
            for k in range(inst.n_objects):
                if col[k] >= 0:
                    arr[k] = int(truepl[s, col[k]] - inst.tables.first[k])
                else:  # found: any placement the belief still allows (it shows nothing new)
                    arr[k] = int(np.flatnonzero(inst.tables.obj == k)[0] - inst.tables.first[k])
            got = okern.skip_cost(order, *sk._arrays(b, col, truepl[s:s + 1]))
            want = _replay_skip_found(inst, b, order, arr)
            assert got == pytest.approx(want, rel=1e-12, abs=1e-9)


def _replay_skip_found(inst, belief, order, arr):
    """As :func:`_replay_skip`, objects already found ignored (their placement is moot)."""
    fm = found_masks(inst, tuple(arr))
    b = belief
    cost = 0.0
    for j in order:
        if b.done:
            break
        if b.p_any[j] <= 0:
            continue
        cost += float(inst.cost[b.node, j])
        b = b.observe_mask(int(j), fm.get(int(j), 0) & ~belief.found)
    assert b.done
    return cost


def test_skip_cost_converges_to_the_enumerated_expectation():
    """Many samples: the mean is the exact expectation over every arrangement (enumerated,
    replayed hunt by hunt)."""
    inst = paper_rule(7, n_objects=3, seed=11)
    b = Belief.prior(inst)
    order = np.array([n for n in b.candidates if n != inst.start], dtype=np.int64)
    exact = sum(p * _replay_skip(inst, b.observe_mask(inst.start, found_masks(inst, arr)
                                                      .get(inst.start, 0)), order, arr)
                for arr, p in inst.all_arrangements())
    sk = SkipOrder(inst)
    # the start first: the kernel's order starts at the robot's node (start is visited)
    b0 = Belief.prior(inst)
    u = np.random.default_rng(0).random((40_000, inst.n_objects))
    full = np.concatenate([[inst.start], order]).astype(np.int64)
    got = sk.value(b0, full, u)
    assert got == pytest.approx(exact, rel=0.01)


def test_draw_placements_follows_the_posterior_and_never_a_dead_placement():
    inst = paper_rule(8, n_objects=3, seed=2)
    b = _after_start(inst)
    a = int(b.candidates[0])
    p, m = outcome_distribution(b, a)[0]
    b = b.observe_mask(a, m)
    sk = SkipOrder(inst)
    u = np.random.default_rng(1).random((20_000, inst.n_objects))
    col, truepl = sk.samples(b, u)
    post = b.placement_posterior
    assert (post[truepl] > 0).all()
    for k in b.unfound:
        lo, hi = inst.tables.first[k], inst.tables.first[k] + len(inst.objects[k].placements)
        freq = np.bincount(truepl[:, col[k]] - lo, minlength=hi - lo) / len(u)
        want = post[lo:hi] / post[lo:hi].sum()
        assert np.abs(freq - want).max() < 0.02


@settings(max_examples=15, deadline=None)
@given(seed=st.integers(0, 10_000), n=st.integers(5, 10), k=st.integers(1, 4),
       horizon=st.sampled_from([0, 2]))
def test_improve_skip_is_a_permutation_no_worse_and_scored_right(seed, n, k, horizon):
    inst = random_instance(n, k, seed, walls=False)
    rng = np.random.default_rng(seed)
    sk = SkipOrder(inst)
    for b in _some_beliefs(inst, rng, 2):
        start = rng.permutation(b.candidates).astype(np.int64)
        u = rng.random((16, inst.n_objects))
        c0 = sk.value(b, start, u)
        out, c = sk.improve(b, start, u, 10, 3, horizon)
        assert sorted(out.tolist()) == sorted(b.candidates.tolist())
        assert c == pytest.approx(sk.value(b, out, u), rel=1e-12)
        assert c <= c0 * (1 + 1e-9)


@pytest.mark.parametrize("seed", range(6))
def test_ruin_recreate_skip_is_a_permutation_no_worse_and_scored_right(seed):
    """Ruin-and-recreate keeps every candidate once, returns the skip cost of what it returns
    (on the same arrangements), never worse than the start, and accepts only improvements."""
    inst = random_instance(10, 3, seed, walls=seed % 2 == 1)
    rng = np.random.default_rng(seed)
    sk = SkipOrder(inst)
    for b in _some_beliefs(inst, rng, 2):
        order = rng.permutation(b.candidates).astype(np.int64)
        u = rng.random((12, inst.n_objects))
        col, truepl = sk.samples(b, u)
        arrays = sk._arrays(b, col, truepl)
        ruins = np.stack([rng.integers(0, 2, 40), rng.integers(0, 99, 40),
                          rng.integers(2, 6, 40)], axis=1)
        c0 = okern.skip_cost(order, *arrays)
        out, c, accepted = okern.ruin_recreate_skip(order, *arrays, ruins)
        assert sorted(out.tolist()) == sorted(order.tolist())
        assert c == pytest.approx(okern.skip_cost(out, *arrays), rel=1e-12)
        assert c <= c0 * (1 + 1e-12)
        if accepted == 0:
            assert out.tolist() == order.tolist()
        else:
            assert c < c0


def test_mcts_root_search_settings_are_checked_and_named():
    with pytest.raises(ValueError, match="root_search='fast'"):
        get("mcts", root_search="fast")


@pytest.mark.parametrize("search", ["opt", "insertion", "skip", "apriori"])
def test_every_root_search_gives_a_deterministic_valid_mcts(search):
    """A seeded budget: two fresh policies choose the same move at every belief visited."""
    inst = paper_rule(10, n_objects=4, seed=4)
    rng = np.random.default_rng(0)
    for b in _some_beliefs(inst, rng, 3):
        moves = []
        for _ in range(2):
            pol = get("mcts", n_simulations=30, estimator="plan", root_search=search, seed=2)
            pol.prepare(inst)
            moves.append(pol.choose(b))
        assert moves[0] == moves[1] and moves[0] in set(b.candidates.tolist())
