"""The paper's three heuristics: their choices, their tie-breaks, expected costs by hand."""

from __future__ import annotations

import pytest
from conftest import expected_by_enumeration

from sh_opt import Belief, Instance
from sh_opt.policies import get


def choice(inst: Instance, name: str) -> str:
    """The first node a policy picks from the prior (start observed, nothing there)."""
    pol = get(name)
    pol.prepare(inst)
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    return inst.nodes[pol.choose(b)]


def fork(ca: float, cb: float, pa: float, pb: float, nodes=("s", "a", "b")) -> Instance:
    """Start ``s``, nodes ``a`` (cost ``ca``) and ``b`` (cost ``cb``); one object, ``a``
    with ``pa`` and ``b`` with ``pb``; a-b costs ``ca + cb`` (the matrix is metric)."""
    s, a, b = nodes
    return Instance.from_matrix(
        [[0, ca, cb], [ca, 0, ca + cb], [cb, ca + cb, 0]],
        {"obj": {a: pa, b: pb}}, nodes=list(nodes), start=s,
    )


# ---------------------------------------------------------------------- proximity
@pytest.mark.parametrize(
    ("cb", "expected"),
    [(2.0, "b"), (2.0 * (1 + 1e-10), "b"), (2.0 * (1 + 1e-8), "a")],
    ids=["exact-tie", "within-1e-9", "beyond-tolerance"],
)
def test_proximity_breaks_cost_ties_by_higher_probability(cb, expected):
    """a at 2 (p 0.3), b at ``cb`` (p 0.7): a cost tie (exact or within 1e-9 relative) goes to
    the more probable ``b``; a real difference of 1e-8 goes to the nearer ``a``."""
    assert choice(fork(2.0, cb, 0.3, 0.7), "proximity") == expected


def test_proximity_breaks_full_ties_by_node_order():
    """Same cost, same probability: the node with the lower index (``y`` before ``x``) wins."""
    assert choice(fork(2.0, 2.0, 0.5, 0.5, nodes=("s", "y", "x")), "proximity") == "y"


def test_proximity_skips_nodes_that_cannot_hold_an_object():
    """An empty node at cost 0.5 is never chosen; the nearest possible node is."""
    inst = Instance.from_matrix(
        [[0, 0.5, 2, 3], [0.5, 0, 2, 3], [2, 2, 0, 4], [3, 3, 4, 0]],
        {"obj": {"b": 0.4, "c": 0.6}}, nodes=["s", "e", "b", "c"], start="s",
    )
    assert choice(inst, "proximity") == "b"


# ---------------------------------------------------------------------- probability
@pytest.mark.parametrize(
    ("pa", "expected"),
    [(0.5, "b"), (0.5 + 5e-11, "b"), (0.5 + 1e-8, "a")],
    ids=["exact-tie", "within-1e-9", "beyond-tolerance"],
)
def test_probability_breaks_ties_by_shorter_travel(pa, expected):
    """a at 3, b at 2; p_a = ``pa``, p_b = 1 - ``pa``: ties (exact, or a relative difference of
    2e-10) go to the nearer ``b``; a difference of 2e-8 goes to the more probable ``a``."""
    assert choice(fork(3.0, 2.0, pa, 1.0 - pa), "probability") == expected


def test_probability_breaks_full_ties_by_node_order():
    """Same probability, same cost: the lower node index wins."""
    assert choice(fork(2.0, 2.0, 0.5, 0.5, nodes=("s", "y", "x")), "probability") == "y"


# ---------------------------------------------------------------------- prob-prox
@pytest.mark.parametrize(
    ("pa", "expected"),
    [(0.25, "a"), (0.25 - 1e-11, "a"), (0.25 - 1e-8, "b")],
    ids=["exact-tie", "within-1e-9", "beyond-tolerance"],
)
def test_prob_prox_breaks_ties_by_distance(pa, expected):
    """a at 1 with ``pa``, b at 3 with 1 - ``pa``: scores 0.25 and 0.25 tie, and so do
    0.25 - 1e-11 against 0.25 + 3.3e-12 (b better by a relative 5e-11): the nearer ``a``.
    At 0.25 - 1e-8 the difference is real and ``b`` wins."""
    if pa == 0.25 - 1e-11:
        assert (1.0 - pa) / 3.0 > pa / 1.0  # raw floats alone would pick b
    assert choice(fork(1.0, 3.0, pa, 1.0 - pa), "prob-prox") == expected


def test_prob_prox_breaks_full_ties_by_node_order():
    """Same ratio and cost: the lower node index wins."""
    assert choice(fork(1.0, 1.0, 0.5, 0.5, nodes=("s", "y", "x")), "prob-prox") == "y"


def test_prob_prox_takes_a_node_at_zero_cost_first():
    """A node at cost 0 from the current one scores +inf, however unlikely."""
    inst = Instance.from_matrix(
        [[0, 0, 1], [0, 0, 1], [1, 1, 0]],
        {"obj": {"a": 0.01, "b": 0.99}}, nodes=["s", "a", "b"], start="s",
    )
    assert choice(inst, "prob-prox") == "a"


def test_heuristics_use_shortest_path_costs_not_direct_edges():
    """Direct s-b costs 10 but s-a-b costs 2: prob-prox scores b as 0.9 / 2 = 0.45 > 0.1."""
    inst = Instance.from_matrix(
        [[0, 1, 10], [1, 0, 1], [10, 1, 0]],
        {"obj": {"a": 0.1, "b": 0.9}}, nodes=["s", "a", "b"], start="s",
    )
    assert inst.cost[0, 2] == 2.0
    assert choice(inst, "prob-prox") == "b"
    assert choice(inst, "proximity") == "a"


# ---------------------------------------------------------------------- expected costs
def test_proximity_expected_cost_on_box4(box):
    """Order a, b, c (from a, b at 2 is nearer than c at 4).

    box at a (0.15): 1; at b (0.35): 1 + 2 = 3; at c (0.5): 1 + 2 + 3 = 6.
    E = 0.15 + 1.05 + 3 = 4.2.
    """
    assert expected_by_enumeration(box, "proximity") == pytest.approx(4.2, rel=1e-12)


def test_probability_expected_cost_on_box4(box):
    """Order c (0.5), then b (0.35 > 0.15), then a.

    at c: 4; at b: 4 + 3 = 7; at a: 4 + 3 + 2 = 9. E = 2 + 2.45 + 1.35 = 5.8.
    """
    assert expected_by_enumeration(box, "probability") == pytest.approx(5.8, rel=1e-12)


def test_prob_prox_expected_cost_on_box4(box):
    """Scores from s: a 0.15, b 0.175, c 0.125 -> b. Not there: posterior a 0.15/0.65,
    c 0.5/0.65; from b: a 0.2308/2 = 0.115, c 0.769/3 = 0.256 -> c, then a.

    at b: 2; at c: 2 + 3 = 5; at a: 2 + 3 + 4 = 9. E = 0.7 + 2.5 + 1.35 = 4.55.
    """
    assert expected_by_enumeration(box, "prob-prox") == pytest.approx(4.55, rel=1e-12)


def test_proximity_expected_cost_with_two_objects(four):
    """two4, arrangements (cup, key): (a,b) 0.1, (a,c) 0.1, (b,b) 0.4, (b,c) 0.4.

    Proximity goes to a (1). From a, b and c both cost 3 and both have p 0.5 (cup found) or
    b has 1 > 0.5 (cup not found): b. Then c if the key is still missing.
    (a,b): 1 + 3 = 4; (a,c): 1 + 3 + 2 = 6; (b,b): 4; (b,c): 6. E = 0.5 * 4 + 0.5 * 6 = 5.
    """
    assert expected_by_enumeration(four, "proximity") == pytest.approx(5.0, rel=1e-12)


@pytest.mark.parametrize("name", ["probability", "prob-prox"])
def test_probability_and_prob_prox_expected_cost_with_two_objects(four, name):
    """two4: both go to b first (p 0.9; ratio 0.225 beats a 0.2 and c 0.167).

    (b,b) 0.4: 4. (b,c) 0.4: then c, 4 + 2 = 6. (a,b) 0.1: then a, 4 + 3 = 7.
    (a,c) 0.1: a and c both certain; probability takes the nearer c, prob-prox the better
    ratio 1/2 > 1/3 (c): 4 + 2 + 3 = 9. E = 1.6 + 2.4 + 0.7 + 0.9 = 5.6.
    """
    assert expected_by_enumeration(four, name) == pytest.approx(5.6, rel=1e-12)


def test_heuristics_on_a_single_object_line(tiny_line):
    """line3: every heuristic goes to a first (nearer; equal p; ratio 0.5 > 0.25).

    mug at a: 1; at b: 2. E = 1.5 for all three.
    """
    for name in ("proximity", "probability", "prob-prox"):
        assert expected_by_enumeration(tiny_line, name) == pytest.approx(1.5, rel=1e-12)
