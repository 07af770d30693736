"""The reference hunt loop: free start observation, movement models, refusal of bad policies."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import expected_by_enumeration
from hypothesis import given, settings
from hypothesis import strategies as st

from sh_opt import Instance, PolicyError, run_hunt
from sh_opt.hunt import check_movement, found_at, step
from sh_opt.policies import Policy, get


def prepared(name: str, inst: Instance) -> Policy:
    pol = get(name)
    pol.prepare(inst)
    return pol


class Stay(Policy):
    """Chooses the node it stands on (an invalid move)."""

    name = "test-stay"

    def choose(self, belief):
        return belief.node


class OffMap(Policy):
    """Chooses a node index that does not exist."""

    name = "test-off-map"

    def choose(self, belief):
        return self.instance_.n_nodes


class Yes(Policy):
    """Chooses ``True`` (a bool, not a node index)."""

    name = "test-yes"

    def choose(self, belief):
        return True


class PingPong(Policy):
    """Alternates between the first two nodes forever."""

    name = "test-ping-pong"

    def choose(self, belief):
        return 1 if belief.node == 0 else 0


def test_object_at_the_start_is_found_at_no_cost():
    """The start is observed for free before the first move."""
    inst = Instance.from_matrix([[0, 5], [5, 0]], {"mug": {"s": 1.0}}, nodes=["s", "t"], start="s")
    rec = run_hunt(inst, prepared("prob-prox", inst), (0,))
    assert (rec.cost, rec.path, rec.visits) == (0.0, (0,), 0)


def test_record_holds_path_cost_and_visits(box):
    """box4, box at c, probability: straight to c (prob 0.5) at cost 4."""
    rec = run_hunt(box, prepared("probability", box), (2,))
    assert rec.path == (0, 3)
    assert rec.cost == 4.0
    assert rec.visits == 1
    assert rec.decision_time_s >= 0


def test_walk_observes_the_nodes_it_passes(corr):
    """corridor, ball at b, hat at a, probability heads for b (p 0.9).

    walk: s -> a (hat seen on the way) -> b: cost 2. direct: s -> b (cost 2) sees only b,
    then back to a for the hat: cost 3.
    """
    pol = prepared("probability", corr)
    walk = run_hunt(corr, pol, (0, 0), "walk")
    direct = run_hunt(corr, pol, (0, 0), "direct")
    names = corr.nodes
    assert [names[n] for n in walk.path] == ["s", "a", "b"] and walk.cost == 2.0
    assert [names[n] for n in direct.path] == ["s", "b", "a"] and direct.cost == 3.0


def test_walk_re_decides_at_every_node(corr):
    """corridor, ball and hat at c: at a (hat missing) c becomes certain (p 1) and the walk
    turns back through s: s, a, s, c at cost 1 + 1 + 3 = 5; direct goes s, b, c: 2 + 5 = 7."""
    pol = prepared("probability", corr)
    walk = run_hunt(corr, pol, (1, 1), "walk")
    direct = run_hunt(corr, pol, (1, 1), "direct")
    assert [corr.nodes[n] for n in walk.path] == ["s", "a", "s", "c"] and walk.cost == 5.0
    assert [corr.nodes[n] for n in direct.path] == ["s", "b", "c"] and direct.cost == 7.0


def test_expected_cost_differs_between_walk_and_direct(corr):
    """probability on corridor; arrangements (ball, hat): (b,a) .45, (b,c) .45, (c,a) .05,
    (c,c) .05.

    direct: (b,a) s,b,a = 3; (b,c) s,b,a,c = 2 + 1 + 4 = 7; (c,a) s,b,c,a = 2 + 5 + 4 = 11;
    (c,c) s,b,c = 7. E = 1.35 + 3.15 + 0.55 + 0.35 = 5.4.
    walk: (b,a) s,a,b = 2; (c,a) s,a,b,a,s,c = 7; (c,c) s,a,s,c = 5;
    (b,c) s,a,s,c,s,a,b = 10. E = 0.9 + 0.35 + 0.25 + 4.5 = 6.0.
    """
    assert expected_by_enumeration(corr, "probability", "direct") == pytest.approx(5.4)
    assert expected_by_enumeration(corr, "probability", "walk") == pytest.approx(6.0)


def test_walk_and_direct_agree_when_nothing_lies_on_the_way(corr):
    """proximity on corridor only moves to neighbours or past seen nodes: E = 4.75 for both.

    (b,a) .45: s,a,b = 2; (c,a) .05: s,a,b,c = 7; (b,c) .45: 7; (c,c) .05: 7.
    """
    for movement in ("direct", "walk"):
        assert expected_by_enumeration(corr, "proximity", movement) == pytest.approx(4.75)


def test_found_at_sees_multi_node_placements():
    """A lamp visible from {a, b}: found at a and at b, not at s."""
    inst = Instance.from_matrix(
        [[0, 1, 1], [1, 0, 1], [1, 1, 0]],
        {"lamp": {("a", "b"): 1.0}, "pen": {"b": 1.0}}, nodes=["s", "a", "b"], start="s",
    )
    assert [found_at(inst, (0, 0), n) for n in range(3)] == [0b00, 0b01, 0b11]


def test_step_follows_the_map_only_when_walking(corr):
    """From s to b: walk moves to a (next hop), direct jumps to b."""
    assert step(corr, "walk", 0, 2) == 1
    assert step(corr, "direct", 0, 2) == 2


GRAPHS = st.integers(1, 9).flatmap(lambda n: st.tuples(
    st.just(n),
    st.dictionaries(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
                    st.sampled_from([0.0, 1.0, 2.0, 2.5]), max_size=3 * n),
))


def _incomplete_map(graph) -> Instance:
    n, costs = graph
    edges = {(min(a, b), max(a, b)): c for (a, b), c in costs.items() if a != b}
    return Instance.from_edges([(str(a), str(b), c) for (a, b), c in edges.items()],
                               {"m": {"0": 1.0}}, start="0", nodes=[str(i) for i in range(n)])


@settings(max_examples=60, deadline=None)
@given(GRAPHS)
def test_closure_equals_floyd_warshall_and_routes_cost_what_it_says(graph):
    """Random incomplete maps with zero-cost edges: the closure is a plain Floyd-Warshall on
    the edges (a path of zero edges costs exactly 0), and each route's edges add up to it."""
    inst = _incomplete_map(graph)
    n = inst.n_nodes
    want = np.array(inst.direct)
    for k in range(n):
        want = np.minimum(want, want[:, [k]] + want[[k], :])
    assert np.array_equal(inst.cost, want)
    for a in range(n):
        for b in range(n):
            if np.isfinite(want[a, b]):
                r = inst.route(a, b)
                assert sum(inst.direct[x, y] for x, y in zip(r, r[1:], strict=False)) == want[a, b]


def test_a_path_of_zero_cost_edges_costs_zero():
    """s -0- a -0- b: e(s, b) is 0 exactly (it was 2 x the smallest float), so prob-prox
    scores b as a node at zero cost."""
    inst = Instance.from_edges([("s", "a", 0.0), ("a", "b", 0.0), ("b", "c", 1.0)],
                               {"m": {"a": 0.5, "c": 0.5}}, start="s")
    assert inst.cost[0].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert inst.route(0, 2) == [0, 1, 2]


@settings(max_examples=60, deadline=None)
@given(GRAPHS)
def test_next_hop_is_the_second_node_of_route(graph):
    """On random incomplete maps (zero costs, ties, unreachable nodes) next_hop[a, b] is
    route(a, b)[1], next_hop[a, a] = a, and -1 where b cannot be reached."""
    inst = _incomplete_map(graph)
    n = inst.n_nodes
    want = np.full((n, n), -1)
    for a in range(n):
        for b in range(n):
            if np.isfinite(inst.cost[a, b]):
                want[a, b] = a if a == b else inst.route(a, b)[1]
    assert np.array_equal(inst.next_hop, want)


@pytest.mark.parametrize("movement", ["direct", "walk"])
def test_a_move_to_an_unreachable_node_is_refused(movement):
    """z has no edge: choosing it is a PolicyError naming it (direct moved there at infinite
    cost, walk failed with 'negative shift count')."""

    class ToZ(Policy):
        name = "test-to-z"

        def choose(self, belief):
            return 2

    inst = Instance.from_edges([("s", "a", 1.0)], {"m": {"a": 1.0}}, start="s",
                               nodes=["s", "a", "z"])
    pol = ToZ()
    pol.prepare(inst)
    with pytest.raises(PolicyError, match="chose node 'z', which cannot be reached from 's'"):
        run_hunt(inst, pol, (0,), movement)


def test_unknown_movement_is_refused():
    """The message lists the known models."""
    with pytest.raises(ValueError, match="unknown movement 'fly'; expected one of direct, walk"):
        check_movement("fly")


@pytest.mark.parametrize(
    ("policy", "message"),
    [
        (Stay, "chose the current node 's'"),
        (OffMap, "chose 3, not a node index"),
        (Yes, "chose True, not a node index"),
        (PingPong, "loops"),
    ],
)
def test_bad_policies_are_stopped_with_a_clear_error(tiny_line, policy, message):
    """A move to the current node, an index off the map and a loop raise PolicyError."""
    pol = policy()
    pol.prepare(tiny_line)
    with pytest.raises(PolicyError, match=message):
        run_hunt(tiny_line, pol, (1,))
