"""bayes-open-loop: the subset DP against the paper's brute force, by hand and by hypothesis."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from sh_opt import Instance, evaluate, policies, start
from sh_opt.belief import Belief, outcome_distribution
from sh_opt.errors import PolicyError
from sh_opt.hunt import found_at
from sh_opt.policies.bayes import (
    brute_force_values,
    open_loop_values,
    unfinished_probabilities,
)


def _after_start(inst: Instance, arrangement: tuple[int, ...] | None = None) -> Belief:
    arr = arrangement if arrangement is not None else (0,) * inst.n_objects
    return Belief.prior(inst).observe_mask(inst.start, found_at(inst, arr, inst.start))


@pytest.mark.parametrize("engine", ["numba", "numpy"])
def test_unfinished_probability_depends_on_the_visited_set_by_hand(engine):
    """A at 1 or 2 (1/2 each), B at 2, C seen from {1, 2} (0.4) or from 3 (0.6).

    Q(S) = 1 - P(A seen) P(B seen) P(C seen) after visiting S.
    """
    inst = Instance.from_matrix(
        np.ones((4, 4)) - np.eye(4),
        {"A": {"1": 0.5, "2": 0.5}, "B": {"2": 1.0}, "C": {("1", "2"): 0.4, "3": 0.6}},
    )
    b = _after_start(inst)
    cand = b.candidates
    assert cand.tolist() == [1, 2, 3]
    q = unfinished_probabilities(b, cand, engine)
    # bit 0 = node 1, bit 1 = node 2, bit 2 = node 3
    expected = {
        0b000: 1.0,
        0b001: 1.0,  # B not seen
        0b010: 1 - 0.5 * 1.0 * 0.4,
        0b011: 1 - 1.0 * 1.0 * 0.4,
        0b100: 1.0,
        0b110: 1 - 0.5 * 1.0 * 1.0,
        0b111: 0.0,
    }
    for s, value in expected.items():
        assert q[s] == pytest.approx(value, abs=1e-12), bin(s)


def test_first_node_values_by_hand():
    """Mug at 1 (0.3, cost 1) or 2 (0.7, cost 2), e12 = 2.

    Order (1, 2): 1 + 0.7 * 2 = 2.4; order (2, 1): 2 + 0.3 * 2 = 2.6; so go to node 1.
    """
    inst = Instance.from_matrix([[0, 1, 2], [1, 0, 2], [2, 2, 0]], {"mug": {"1": 0.3, "2": 0.7}})
    b = _after_start(inst)
    cand, values = open_loop_values(b)
    assert cand.tolist() == [1, 2]
    assert values == pytest.approx([2.4, 2.6])
    assert brute_force_values(b)[1] == pytest.approx([2.4, 2.6])
    assert evaluate(inst, "bayes-open-loop").expected_cost == pytest.approx(2.4)


def test_open_loop_beats_the_heuristics_where_they_are_greedy():
    """Start 0; node 1 at cost 1 holds the mug w.p. 0.2; nodes 2, 3 at cost 3, 1 apart, 0.4 each.

    Best orders from each first node: (1, 2, 3): 1 + 0.8 * 3 + 0.4 * 1 = 3.8;
    (2, 3, 1) and (3, 2, 1): 3 + 0.6 * 1 + 0.2 * 3 = 4.2. Probability goes to 2 first.
    """
    cost = [[0, 1, 3, 3], [1, 0, 3, 3], [3, 3, 0, 1], [3, 3, 1, 0]]
    inst = Instance.from_matrix(cost, {"mug": {"1": 0.2, "2": 0.4, "3": 0.4}})
    cand, values = open_loop_values(_after_start(inst))
    assert values == pytest.approx([3.8, 4.2, 4.2])
    assert evaluate(inst, "bayes-open-loop").expected_cost == pytest.approx(3.8)
    assert evaluate(inst, "probability").expected_cost == pytest.approx(4.2)


# ---------------------------------------------------------------------- hypothesis
@st.composite
def instances(draw, max_nodes: int = 6, max_objects: int = 3):
    """Random small instances: any symmetric costs, 1-3 objects, 1-3 placements, some shared."""
    n = draw(st.integers(2, max_nodes))
    w = draw(st.lists(st.integers(1, 20), min_size=n * n, max_size=n * n))
    m = np.array(w, dtype=float).reshape(n, n)
    m = np.minimum(m, m.T)
    np.fill_diagonal(m, 0)
    objects = {}
    for o in range(draw(st.integers(1, max_objects))):
        k = draw(st.integers(1, min(3, n)))
        nodes = draw(st.lists(st.integers(0, n - 1), min_size=k, max_size=k, unique=True))
        raw = draw(st.lists(st.integers(1, 9), min_size=k, max_size=k))
        probs = np.array(raw, dtype=float) / sum(raw)
        placements = {}
        for i, (v, p) in enumerate(zip(nodes, probs, strict=True)):
            if i == 1 and draw(st.booleans()) and n > 2:  # a placement seen from two nodes
                other = (v + 1) % n
                key = (str(v), str(other)) if other != nodes[0] else str(v)
            else:
                key = str(v)
            placements[key] = float(p)
        if abs(sum(placements.values()) - 1) > 1e-12:
            continue
        objects[f"o{o}"] = placements
    if not objects:
        objects = {"o": {str(n - 1): 1.0}}
    return Instance.from_matrix(m, objects)


def _reachable_beliefs(inst: Instance, depth: int = 2) -> list[Belief]:
    """Beliefs after the start observation and up to ``depth`` further observed nodes."""
    prior = Belief.prior(inst)
    layer = [prior.observe_mask(inst.start, f) for _, f in outcome_distribution(prior, inst.start)]
    out = []
    for _ in range(depth + 1):
        nxt = []
        for b in layer:
            if b.done:
                continue
            out.append(b)
            for n in b.candidates[:2]:
                nxt += [b.observe_mask(int(n), f) for _, f in outcome_distribution(b, int(n))]
        layer = nxt
    return out


@settings(max_examples=150, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances())
def test_dp_and_brute_force_give_equal_values_and_the_same_node(inst):
    """On every reachable belief both DP engines' first-node values equal the brute force's."""
    dp, brute = policies.get("bayes-open-loop"), policies.get("bayes-open-loop-brute")
    dp.prepare(inst)
    brute.prepare(inst)
    for b in _reachable_beliefs(inst):
        c1, v1 = open_loop_values(b)
        c2, v2 = brute_force_values(b)
        assert c1.tolist() == c2.tolist()
        np.testing.assert_allclose(v1, v2, rtol=1e-9, atol=1e-12)
        np.testing.assert_allclose(open_loop_values(b, "numpy")[1], v2, rtol=1e-9, atol=1e-12)
        assert dp.choose(b) == brute.choose(b)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(max_nodes=5))
def test_replanning_costs_no_more_than_the_best_open_loop_plan(inst):
    """Re-planning at every step is at least as good as following the first plan to the end.

    The exact value of bayes-open-loop is at most the expectation, over the free look at the
    start, of the best open-loop order's value (see formulations/bayes_open_loop.md).
    """
    prior = Belief.prior(inst)
    plan = 0.0
    for p, f in outcome_distribution(prior, inst.start):
        b = prior.observe_mask(inst.start, f)
        if not b.done:
            plan += p * float(open_loop_values(b)[1].min())
    value = evaluate(inst, "bayes-open-loop").expected_cost
    assert value <= plan * (1 + 1e-9) + 1e-12


@pytest.mark.parametrize("movement", ["direct", "walk"])
def test_exact_value_of_dp_and_brute_force_policies_agree(movement):
    """Both registered versions make the same decisions, so their exact values are equal."""
    inst = Instance.from_edges(
        [("s", "a", 2), ("a", "b", 1), ("b", "c", 2), ("s", "c", 4), ("a", "c", 2.5)],
        {"x": {"a": 0.3, "b": 0.3, "c": 0.4}, "y": {"b": 0.5, "c": 0.5}},
        start="s",
    )
    dp = evaluate(inst, "bayes-open-loop", movement)
    brute = evaluate(inst, "bayes-open-loop-brute", movement)
    assert dp.expected_cost == pytest.approx(brute.expected_cost, rel=1e-12)
    assert dp.values == pytest.approx(brute.values)


def test_too_many_candidate_nodes_is_an_error_before_the_hunt():
    """prepare() refuses an instance beyond max_nodes and names the count and the limit."""
    inst = Instance.from_matrix(
        np.ones((5, 5)) - np.eye(5), {"mug": {str(i): 0.25 for i in range(1, 5)}}, name="five"
    )
    with pytest.raises(PolicyError, match=r"4 candidate nodes on 'five' exceed max_nodes=3"):
        policies.get("bayes-open-loop", max_nodes=3).prepare(inst)
    with pytest.raises(PolicyError, match="4! permutations"):
        policies.get("bayes-open-loop-brute", max_nodes=3).prepare(inst)


def test_drives_a_stepping_session():
    """The policy works through sh_opt.start like every other policy."""
    inst = Instance.from_matrix([[0, 1, 2], [1, 0, 2], [2, 2, 0]], {"mug": {"1": 0.3, "2": 0.7}})
    s = start(inst, "bayes-open-loop")
    s.observe("0", [])
    assert s.next_node() == "1"


def test_brute_force_is_a_reference_policy_left_out_of_all():
    """'all' means the usable policies; the exponential brute force is listed only on request."""
    assert "bayes-open-loop" in policies.available()
    assert "bayes-open-loop-brute" not in policies.available()
    assert "bayes-open-loop-brute" in policies.available(include_reference=True)


def test_unknown_engine_is_rejected():
    """engine must be numba or numpy."""
    with pytest.raises(ValueError, match="engine='cuda' not understood"):
        policies.get("bayes-open-loop", engine="cuda")


@settings(max_examples=20, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(instances(max_nodes=5))
def test_permuting_every_unvisited_node_as_the_paper_does_changes_no_value(inst):
    """Zero-probability nodes never help: the paper's literal search has the same values."""
    for b in _reachable_beliefs(inst, depth=1):
        cand, values = open_loop_values(b)
        nodes, literal = brute_force_values(b, over="unvisited")
        assert literal.min() == pytest.approx(values.min(), rel=1e-9, abs=1e-12)
        np.testing.assert_allclose(literal[np.isin(nodes, cand)], values, rtol=1e-9, atol=1e-12)


def test_the_kernels_take_named_inputs_and_agree_with_numpy():
    """LivePlacements / OpenLoop NamedTuples go into the compiled kernels (fields by name);
    the numba and numpy engines give the same Q and first-node values."""
    from sh_opt.policies import _bayes_kernels
    from sh_opt.policies.bayes import LivePlacements, OpenLoop, unfinished_probabilities

    q = _bayes_kernels.unfinished(LivePlacements(
        cols=np.array([0, 0], dtype=np.int64), masks=np.array([0b01, 0b10], dtype=np.int64),
        probs=np.array([0.3, 0.7]), n_objects=1, n_candidates=2))
    assert q.tolist() == pytest.approx([1.0, 0.7, 0.3, 0.0])
    values = _bayes_kernels.first_node_values(OpenLoop(
        q=q, e=np.array([[0.0, 2.0], [2.0, 0.0]]), first=np.array([1.0, 2.0])))
    assert values.tolist() == pytest.approx([2.4, 2.6])  # the hand values above
    inst = Instance.from_matrix([[0, 1, 2, 3], [1, 0, 2, 2], [2, 2, 0, 1], [3, 2, 1, 0]],
                                {"a": {"1": 0.3, "2": 0.7}, "b": {"2": 0.5, "3": 0.5}})
    b = _after_start(inst)
    assert np.allclose(unfinished_probabilities(b, b.candidates, "numba"),
                       unfinished_probabilities(b, b.candidates, "numpy"))
    assert np.allclose(open_loop_values(b, "numba")[1], open_loop_values(b, "numpy")[1])
