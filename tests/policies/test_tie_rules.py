"""The tie rules the README's policy table states for `salesman` and `bayes-open-loop`.

`salesman` follows Held–Karp's path (up to ``EXACT_MAX_NODES`` support nodes). Among equally
short paths (exactly equal sums) Held–Karp keeps the one whose **last** node has the lowest
index, then the lowest second-to-last node, and so on back to the start: the least path when
paths are compared from their end (``held_karp_path`` picks the end node, then each
predecessor, by ``argmin``, which returns the first, lowest-positioned, minimum).
`salesman-replan` plans exactly by its own compiled Held–Karp (up to ``EXACT_MAX_NODES`` = 12
candidates) and keeps the same path, bit for bit: the least of the shortest paths compared
from their end, "shortest" by the sums as both dynamic programmes form them (from the start,
along the path), so two orders whose lengths are equal on paper but round differently are not
tied. `bayes-open-loop` breaks ties of the open-loop value by shorter travel, then node order
(``formulations/bayes_open_loop.md``, "The choice").
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest

from sh_opt import Instance, policies
from sh_opt.belief import Belief
from sh_opt.hunt import found_at
from sh_opt.routing import held_karp_path, path_cost

GRID_SEEDS = range(60)


def _tour(inst: Instance) -> list[str]:
    pol = policies.get("salesman")
    pol.prepare(inst, np.random.default_rng(0))
    return pol.info()["tour"]


def test_salesman_on_a_tie_follows_the_path_ending_at_the_lowest_node():
    """Start 0 between nodes 1 and 2 (1 away each, 2 apart): 0-1-2 and 0-2-1 both cost 3.

    Held–Karp keeps the path that ends at the lowest node, node 1: so 0-2-1, not the path
    that visits node 1 first.
    """
    inst = Instance.from_matrix([[0, 1, 1], [1, 0, 2], [1, 2, 0]], {"mug": {"1": .5, "2": .5}})
    assert _tour(inst) == ["0", "2", "1"]


def test_salesman_on_a_tie_of_equal_ends_compares_the_second_to_last_node():
    """Start 0 and nodes 1, 2, 3, every arc 1: all six orders cost 3.

    Two of them end at the lowest node 1 (0-2-3-1 and 0-3-2-1); of those, the lower
    second-to-last node is 2: so 0-3-2-1, the reverse of node order.
    """
    cost = (np.ones((4, 4)) - np.eye(4)).tolist()
    inst = Instance.from_matrix(cost, {"mug": {"1": .4, "2": .3, "3": .3}})
    assert _tour(inst) == ["0", "3", "2", "1"]


@pytest.mark.parametrize("seed", range(40))
def test_held_karp_keeps_the_least_shortest_path_compared_from_its_end(seed):
    """Random symmetric costs in {1, 2} (metric, many exact ties) on 6 nodes: brute force.

    Of all shortest permutations, Held–Karp returns the one whose reversed node sequence is
    least, and `salesman` (nodes in index order) follows that path.
    """
    rng = np.random.default_rng(seed)
    n = 6
    upper = np.triu(rng.integers(1, 3, size=(n, n)), 1)
    c = (upper + upper.T).astype(float)
    nodes = list(range(1, n))
    costs = {p: path_cost(c, (0, *p)) for p in itertools.permutations(nodes)}
    best = min(costs.values())
    expected = min((p for p, v in costs.items() if v == best), key=lambda p: p[::-1])
    assert held_karp_path(c, 0, nodes).order == (0, *expected)
    probs = {str(v): 1 / len(nodes) for v in nodes}
    inst = Instance.from_matrix(c.tolist(), {"mug": probs})
    assert _tour(inst) == [str(v) for v in (0, *expected)]


def _choice(inst: Instance, name: str) -> int:
    pol = policies.get(name)
    pol.prepare(inst, np.random.default_rng(0))
    arr = (0,) * inst.n_objects
    b = Belief.prior(inst).observe_mask(inst.start, found_at(inst, arr, inst.start))
    return pol.choose(b)


@pytest.mark.parametrize("name", ["bayes-open-loop", "bayes-open-loop-brute"])
def test_bayes_open_loop_breaks_a_value_tie_by_shorter_travel_before_node_order(name):
    """Mug at node 1 (2/3, cost 2) or node 2 (1/3, cost 1), e12 = 3.

    Order (1, 2): 2 + 1/3 * 3 = 3; order (2, 1): 1 + 2/3 * 3 = 3.  A tie of values: the
    shorter travel, node 2, wins over node order (which would pick node 1).
    """
    inst = Instance.from_matrix([[0, 2, 1], [2, 0, 3], [1, 3, 0]],
                                {"mug": {"1": 2 / 3, "2": 1 / 3}})
    assert _choice(inst, name) == 2


@pytest.mark.parametrize("name", ["bayes-open-loop", "bayes-open-loop-brute"])
def test_bayes_open_loop_breaks_a_full_tie_by_node_order(name):
    """Mug at node 1 or 2 (1/2 each, cost 1 each, 2 apart): equal values and travel -> node 1."""
    inst = Instance.from_matrix([[0, 1, 1], [1, 0, 2], [1, 2, 0]], {"mug": {"1": .5, "2": .5}})
    assert _choice(inst, name) == 1


# ------------------------------------------------------------------ salesman-replan
def _grid(seed: int, metric: str) -> Instance:
    """5-9 distinct points of a 4 x 4 integer grid, one object spread over every non-start
    node: Manhattan costs (integers, exact sums, many ties) or Euclidean costs (ties on
    paper whose floating-point sums may differ in the last bit)."""
    rng = np.random.default_rng(seed)
    n = 5 + seed % 5
    xy = [(int(p) % 4, int(p) // 4) for p in rng.choice(16, size=n, replace=False)]
    names = [str(i) for i in range(n)]
    mug = {"mug": {v: 1 / (n - 1) for v in names[1:]}}
    if metric == "euclidean":
        return Instance.from_coords(dict(zip(names, xy, strict=True)), mug, start="0")
    c = [[abs(a[0] - b[0]) + abs(a[1] - b[1]) for b in xy] for a in xy]
    return Instance.from_matrix(c, mug, nodes=names, start="0")


def _seq_sum(c: np.ndarray, order: tuple[int, ...]) -> float:
    """The path's cost summed as Held–Karp sums it: from the start, one arc at a time."""
    total = 0.0
    for a, b in itertools.pairwise(order):
        total += float(c[a, b])
    return total


def _replan_beliefs(inst: Instance) -> list[Belief]:
    """The belief after the start, and after one fruitless look at the first candidate."""
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    return [b, b.observe_mask(int(b.candidates[0]), 0)]


@pytest.mark.parametrize("metric", ["manhattan", "euclidean"])
@pytest.mark.parametrize("seed", GRID_SEEDS)
def test_replan_keeps_the_least_shortest_path_compared_from_its_end(seed, metric):
    """Brute force on tie-rich grids: of every order of the candidates with the least cost
    (summed from the robot along the path, as Held–Karp sums it), `salesman-replan` plans the
    one whose reversed node sequence is least: `salesman`'s rule, from the robot's node."""
    inst = _grid(seed, metric)
    pol = policies.get("salesman-replan")
    pol.prepare(inst)
    for b in _replan_beliefs(inst):
        cand = [int(v) for v in b.candidates]
        costs = {p: _seq_sum(inst.cost, (b.node, *p)) for p in itertools.permutations(cand)}
        best = min(costs.values())
        expected = min((p for p, v in costs.items() if v == best), key=lambda p: p[::-1])
        assert pol.plan(b) == expected
        assert pol.info()["plans"]["local"] == 0


@pytest.mark.parametrize("seed", range(300))
def test_replan_plans_salesman_held_karp_path_bit_for_bit(seed):
    """Euclidean grids of 5-9 points up to 12 candidates: the compiled Held–Karp of
    `salesman-replan` returns `held_karp_path`'s order on every belief tried (it once took,
    in its backward pass, the first predecessor within a relative 1e-12 of the optimum, so on
    sums that differ only by rounding it could follow another path than `salesman`)."""
    inst = _grid(seed, "euclidean")
    pol = policies.get("salesman-replan")
    pol.prepare(inst)
    for b in _replan_beliefs(inst):
        cand = [int(v) for v in b.candidates]
        assert pol.plan(b) == held_karp_path(inst.cost, b.node, cand).order[1:]


def test_replan_on_a_tie_goes_first_to_the_node_salesman_visits_first():
    """Start 0 one unit from nodes 1 and 2, 2 apart: 0-1-2 and 0-2-1 both cost 3; like
    `salesman`, `salesman-replan` keeps the path ending at node 1, so it goes to node 2."""
    inst = Instance.from_matrix([[0, 1, 1], [1, 0, 2], [1, 2, 0]], {"mug": {"1": .5, "2": .5}})
    pol = policies.get("salesman-replan")
    pol.prepare(inst)
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    assert pol.plan(b) == (2, 1)
    assert pol.choose(b) == 2
