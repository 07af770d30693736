"""salesman-replan and the compiled kernels of the anytime policies (sh_opt.policies.replan,
sh_opt.policies._anytime_kernels): hand-checked plans, kernels against brute force."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import all_arrangements, box4, paper_rule, two_objects4
from hypothesis import given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt import Instance, run_hunt
from sh_opt.belief import Belief
from sh_opt.errors import PolicyError
from sh_opt.policies import _anytime_kernels as kern
from sh_opt.policies import get
from sh_opt.policies._lookahead import BeliefView, key_stream, n_live_arrangements
from sh_opt.policies.bayes import _compute_cost, open_loop_values
from sh_opt.routing import held_karp_path


def _after_start(inst: Instance) -> Belief:
    return Belief.prior(inst).observe_mask(inst.start, 0)


def _detour() -> Instance:
    """s-a 1, a-b 2, b-c 2, a-c 2.5, s-b 3, s-c 3; cup at a or b (0.5 each), key at c.

    The shortest path through {a, b, c} is s-a-b-c (5). When the cup is at a, ``salesman``
    still goes to b (the path is fixed); ``salesman-replan`` goes straight to c.
    """
    return Instance.from_matrix(
        [[0, 1, 3, 3], [1, 0, 2, 2.5], [3, 2, 0, 2], [3, 2.5, 2, 0]],
        {"cup": {"a": 0.5, "b": 0.5}, "key": {"c": 1.0}},
        nodes=["s", "a", "b", "c"], start="s", name="detour",
    )


# ---------------------------------------------------------------------- hand-checked plans
def test_replan_on_box4_by_hand():
    """box4: s-a-b-c costs 1 + 2 + 3 = 6, the least of the six orders; after a, a-b-c (5)
    beats a-c-b (7)."""
    inst = box4()
    pol = get("salesman-replan")
    pol.prepare(inst)
    b = _after_start(inst)
    assert pol.plan(b) == (1, 2, 3)
    assert pol.choose(b) == 1
    b = b.observe_mask(1, 0)
    assert pol.plan(b) == (2, 3)


def test_replan_drops_useless_nodes_where_salesman_does_not():
    inst = _detour()
    cup_at_a_key_at_c = (0, 0)
    strict = get("salesman")
    strict.prepare(inst)
    replan = get("salesman-replan")
    replan.prepare(inst)
    assert run_hunt(inst, strict, cup_at_a_key_at_c).path == (0, 1, 2, 3)
    rec = run_hunt(inst, replan, cup_at_a_key_at_c)
    assert rec.path == (0, 1, 3)
    assert rec.cost == pytest.approx(3.5)
    # expected costs by hand: cup at b -> both s-a-b-c = 5; cup at a -> 5 vs 3.5
    assert sh_opt.evaluate(inst, "salesman").expected_cost == pytest.approx(5.0)
    assert sh_opt.evaluate(inst, "salesman-replan").expected_cost == pytest.approx(4.25)


def test_replan_plans_are_memoised_on_node_and_candidates():
    inst = paper_rule(8, seed=3)
    pol = get("salesman-replan")
    pol.prepare(inst)
    b = _after_start(inst)
    assert pol.plan(b) is pol.plan(b)
    assert pol.info()["plans"]["held-karp"] == 1


@pytest.mark.parametrize("beyond", ["local", "or-tools"])
def test_replan_beyond_the_exact_limit_gives_a_valid_short_path(beyond):
    inst = paper_rule(9, seed=1)
    exact = get("salesman-replan")
    exact.prepare(inst)
    pol = get("salesman-replan", exact_max_nodes=0, beyond=beyond)
    pol.prepare(inst)
    b = _after_start(inst)
    path = pol.plan(b)
    assert sorted(path) == sorted(int(n) for n in b.candidates)
    cost = inst.cost

    def length(p):
        return sum(cost[u, v] for u, v in itertools.pairwise((b.node, *p)))

    assert length(path) >= length(exact.plan(b)) - 1e-9
    assert pol.info()["plans"][beyond] == 1


def test_replan_refuses_bad_settings_and_foreign_beliefs():
    with pytest.raises(ValueError, match="beyond"):
        get("salesman-replan", beyond="magic")
    with pytest.raises(ValueError, match="exact_max_nodes"):
        get("salesman-replan", exact_max_nodes=99)
    pol = get("salesman-replan")
    with pytest.raises(PolicyError, match="not prepared"):
        pol.choose(_after_start(box4()))
    pol.prepare(box4())
    with pytest.raises(PolicyError, match="prepared for"):
        pol.choose(_after_start(two_objects4()))


@pytest.mark.parametrize("name", ["salesman-replan", "rollout", "mcts"])
def test_anytime_policies_refuse_a_belief_of_another_instance(name):
    pol = get(name)
    pol.prepare(box4())
    with pytest.raises(PolicyError, match="prepared for"):
        pol.choose(_after_start(two_objects4()))


# ---------------------------------------------------------------------- kernels
def _matrix(seed: int, m: int, symmetric: bool) -> np.ndarray:
    rng = np.random.default_rng(seed)
    c = rng.uniform(1, 100, size=(m + 1, m + 1))
    if symmetric:
        c = (c + c.T) / 2
    np.fill_diagonal(c, 0)
    return c


def _length(c: np.ndarray, order) -> float:
    return math.fsum(c[u, v] for u, v in itertools.pairwise((0, *(int(i) + 1 for i in order))))


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 9), st.integers(0, 10_000), st.booleans())
def test_held_karp_kernel_matches_the_routing_solver(m, seed, symmetric):
    """The compiled Held–Karp of salesman-replan: the optimum and the very path of
    ``held_karp_path`` (same tie rule)."""
    c = _matrix(seed, m, symmetric)
    e, first = np.ascontiguousarray(c[1:, 1:]), np.ascontiguousarray(c[0, 1:])
    order = kern.held_karp_order(e, first)
    assert sorted(order.tolist()) == list(range(m))
    ref = held_karp_path(c, 0, range(1, m + 1))
    assert _length(c, order) == pytest.approx(ref.cost, rel=1e-12)
    assert tuple(int(i) + 1 for i in order) == tuple(ref.order[1:])  # the same path (b4a403c)


@settings(max_examples=40, deadline=None)
@given(st.integers(1, 9), st.integers(0, 10_000), st.booleans())
def test_local_search_gives_a_permutation_no_shorter_than_the_optimum(m, seed, symmetric):
    c = _matrix(seed, m, symmetric)
    e, first = np.ascontiguousarray(c[1:, 1:]), np.ascontiguousarray(c[0, 1:])
    order = kern.local_order(e, first)
    assert sorted(order.tolist()) == list(range(m))
    assert _length(c, order) >= held_karp_path(c, 0, range(1, m + 1)).cost - 1e-9
    np.testing.assert_array_equal(order, kern.local_order(e, first))  # deterministic
    if m <= 3:  # 2-opt + or-opt is exact on three nodes
        assert _length(c, order) == pytest.approx(held_karp_path(c, 0, range(1, m + 1)).cost)


def _enumerated_open_loop_cost(belief: Belief, nodes) -> float:
    """Expected cost of following ``nodes`` until done, over every live arrangement."""
    inst = belief.instance
    t = inst.tables
    per_object = []
    for k in belief.unfound:
        lo = int(t.first[k])
        post = belief.posterior(k)
        per_object.append([(t.mask[lo + j], float(p)) for j, p in enumerate(post) if p > 0])
    total = 0.0
    for combo in itertools.product(*per_object):
        p = math.prod(q for _, q in combo)
        total += p * _compute_cost(inst.cost, belief.node, tuple(nodes), [m for m, _ in combo])
    return total


@pytest.mark.parametrize("seed", range(6))
def test_open_loop_cost_equals_enumeration_and_its_minimum_is_bayes_open_loop(seed):
    inst = paper_rule(7, n_objects=3, seed=seed)
    b = _after_start(inst)
    view = BeliefView(b)
    m = len(view.cand)
    values = []
    for perm in itertools.permutations(range(m)):
        order = np.array(perm, dtype=np.int64)
        v = kern.open_loop_cost(order, *view.arrays())
        values.append(v)
        if len(values) <= 6:
            assert v == pytest.approx(_enumerated_open_loop_cost(b, view.cand[order]), rel=1e-12)
    assert min(values) == pytest.approx(open_loop_values(b)[1].min(), rel=1e-12)
    start = np.arange(m, dtype=np.int64)
    improved, value = kern.improve_open_loop(start, *view.arrays(), 50)
    assert sorted(improved.tolist()) == list(range(m))
    assert value == pytest.approx(kern.open_loop_cost(improved, *view.arrays()), rel=1e-12)
    assert min(values) - 1e-9 <= value <= kern.open_loop_cost(start, *view.arrays()) + 1e-9


def test_open_loop_cost_with_multi_node_placements():
    """A placement seen from two nodes counts once (the object is found at the first)."""
    inst = Instance.from_dict({
        "nodes": [{"name": n} for n in "sabc"], "start": "s",
        "costs": {"type": "matrix", "matrix": [[0, 1, 2, 3], [1, 0, 1, 2], [2, 1, 0, 1],
                                               [3, 2, 1, 0]]},
        "objects": [{"name": "lamp", "placements": [{"nodes": ["a", "b"], "p": 0.6},
                                                    {"nodes": ["c"], "p": 0.4}]},
                    {"name": "pen", "placements": [{"nodes": ["b"], "p": 0.5},
                                                   {"nodes": ["c"], "p": 0.5}]}],
    })
    b = _after_start(inst)
    view = BeliefView(b)
    for perm in itertools.permutations(range(len(view.cand))):
        order = np.array(perm, dtype=np.int64)
        assert kern.open_loop_cost(order, *view.arrays()) == pytest.approx(
            _enumerated_open_loop_cost(b, view.cand[order]), rel=1e-12)


def test_key_stream_is_a_function_of_seed_and_key():
    a = key_stream(3, (1, 0b1011, 1)).random(4)
    np.testing.assert_array_equal(a, key_stream(3, (1, 0b1011, 1)).random(4))
    assert not np.array_equal(a, key_stream(4, (1, 0b1011, 1)).random(4))
    assert not np.array_equal(a, key_stream(3, (1, 0b1111, 1)).random(4))
    big = key_stream(0, (0, (1 << 200) | 1, 0)).random(2)
    assert not np.array_equal(big, key_stream(0, (0, 1, 0)).random(2))


def test_live_arrangements_count():
    inst = two_objects4()
    b = _after_start(inst)
    assert n_live_arrangements(b) == len(all_arrangements(inst)) == 4
    assert n_live_arrangements(b.observe_mask(3, 0)) == 2  # key not at c: key at b
