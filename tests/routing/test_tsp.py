"""Open shortest paths: Held–Karp against brute force, OR-Tools against Held–Karp, scaling."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sh_opt.routing import (
    HELD_KARP_LIMIT,
    PathResult,
    RoutingError,
    brute_force_path,
    held_karp_path,
    open_path,
    ortools_path,
    path_cost,
)
from sh_opt.routing.ortools_path import SCALE_TARGET, cost_scale, integer_costs

# ---------------------------------------------------------------------- hand-checked paths
#: Four nodes; nearest-neighbour from 0 goes 0-1 (1), then 1-2 (2), then 2-3 (10) = 13,
#: while the optimum is 0-2-1-3: 3 + 2 + 1 = 6.  Other orders: 0-1-3-2 = 1+1+10 = 12,
#: 0-2-3-1 = 3+10+1 = 14, 0-3-1-2 = 9+1+2 = 12, 0-3-2-1 = 9+10+2 = 21.
GREEDY_TRAP = np.array(
    [[0, 1, 3, 9], [1, 0, 2, 1], [3, 2, 0, 10], [9, 1, 10, 0]], dtype=float
)


def test_held_karp_finds_the_hand_computed_optimum_that_greedy_misses():
    """0-2-1-3 costs 6; the greedy order 0-1-2-3 costs 13."""
    r = held_karp_path(GREEDY_TRAP, 0, [1, 2, 3])
    assert r.order == (0, 2, 1, 3)
    assert r.cost == 6.0
    assert (r.method, r.optimal) == ("held-karp", True)
    assert r.visits == (2, 1, 3) and r.start == 0


def test_held_karp_respects_arc_direction():
    """Asymmetric costs: only the arc 1->2 (first matrix) or 2->1 (second) is cheap."""
    one_two = np.array([[0, 1, 1], [9, 0, 1], [9, 10, 0]], dtype=float)  # 0-1-2: 2, 0-2-1: 11
    two_one = np.array([[0, 1, 1], [9, 0, 10], [9, 1, 0]], dtype=float)  # 0-1-2: 11, 0-2-1: 2
    assert held_karp_path(one_two, 0, [1, 2]).order == (0, 1, 2)
    r = held_karp_path(two_one, 0, [1, 2])
    assert (r.order, r.cost) == ((0, 2, 1), 2.0)


def test_held_karp_from_a_middle_start_ignores_the_start_in_the_node_set():
    """Start 2 on the line 0-1-2-3 (unit steps): best is 2-3-1-0 = 1 + 2 + 1 = 4."""
    xs = np.array([0.0, 1.0, 2.0, 3.0])
    c = np.abs(xs[:, None] - xs[None, :])
    r = held_karp_path(c, 2, [0, 1, 2, 3])
    assert r.cost == 4.0
    assert r.order in ((2, 3, 1, 0), (2, 1, 0, 3))  # 2-1-0-3 = 1 + 1 + 3 = 5, so the first
    assert r.order == (2, 3, 1, 0)


def test_empty_node_set_is_the_start_alone():
    """Nothing to visit: the path is the start, at cost 0, proven optimal."""
    r = open_path(GREEDY_TRAP, 3, [])
    assert (r.order, r.cost, r.optimal) == ((3,), 0.0, True)


# ---------------------------------------------------------------------- hypothesis
@st.composite
def path_problems(draw, max_nodes: int = 7):
    """Random, possibly asymmetric and non-metric matrices, a start and a node subset."""
    n = draw(st.integers(1, max_nodes))
    vals = draw(
        st.lists(
            st.one_of(st.just(0.0), st.floats(0, 100, allow_nan=False)),
            min_size=n * n, max_size=n * n,
        )
    )
    c = np.array(vals).reshape(n, n)
    np.fill_diagonal(c, 0.0)
    start = draw(st.integers(0, n - 1))
    nodes = draw(st.lists(st.integers(0, n - 1), unique=True))
    return c, start, nodes


@settings(max_examples=150, deadline=None)
@given(path_problems())
def test_held_karp_equals_brute_force_over_permutations(problem):
    """On any small matrix Held–Karp's cost is the minimum over all permutations."""
    c, start, nodes = problem
    hk = held_karp_path(c, start, nodes)
    bf = brute_force_path(c, start, nodes)
    assert math.isclose(hk.cost, bf.cost, rel_tol=1e-12, abs_tol=1e-9)
    assert hk.cost == path_cost(c, hk.order)
    assert sorted(hk.visits) == sorted(set(nodes) - {start})
    assert hk.order[0] == start


# ---------------------------------------------------------------------- OR-Tools
@pytest.mark.parametrize("seed", range(6))
def test_ortools_is_never_better_than_exact_and_matches_it_on_small_cases(seed):
    """Random asymmetric 6-8 node problems: OR-Tools' cost >= Held–Karp's, here equal."""
    rng = np.random.default_rng(seed)
    n = 6 + seed % 3
    c = rng.uniform(1, 100, size=(n, n))
    np.fill_diagonal(c, 0.0)
    exact = held_karp_path(c, 0, range(1, n))
    heur = ortools_path(c, 0, range(1, n), time_limit_s=0.05)
    assert heur.cost >= exact.cost - 1e-9
    assert math.isclose(heur.cost, exact.cost, rel_tol=1e-9)
    assert (heur.method, heur.optimal) == ("or-tools", False)
    assert sorted(heur.visits) == list(range(1, n))
    assert heur.cost == path_cost(c, heur.order)


def test_ortools_scales_costs_below_one_instead_of_truncating_them_to_zero():
    """Points on a line at x < 0.01 given in zig-zag order: the optimum walks left to right.

    A float cost handed to OR-Tools unscaled would become 0 for every arc, and any order would
    look optimal; the zig-zag index order costs 0.029, more than 3x the optimum 0.009.
    """
    xs = np.array([0.0, 0.009, 0.001, 0.007, 0.003, 0.005])
    c = np.abs(xs[:, None] - xs[None, :])
    r = ortools_path(c, 0, range(1, 6), time_limit_s=0.05)
    assert r.order == (0, 2, 4, 5, 3, 1)
    assert math.isclose(r.cost, 0.009, rel_tol=1e-12)
    assert path_cost(c, range(6)) > 3 * r.cost


def test_the_zig_zag_check_fails_when_costs_are_truncated_to_integers():
    """Control for the test above: with ``scale=1`` every arc rounds to 0 and the order is lost.

    This shows the scaling test can fail: the pitfall it guards against is real.
    """
    xs = np.array([0.0, 0.009, 0.001, 0.007, 0.003, 0.005])
    c = np.abs(xs[:, None] - xs[None, :])
    r = ortools_path(c, 0, range(1, 6), time_limit_s=0.05, scale=1.0)
    assert r.cost > 0.009 + 1e-6


def test_ortools_with_a_solution_limit_gives_the_same_path_every_time():
    """Stopping after a number of solutions (not a time) makes the search reproducible."""
    xy = np.random.default_rng(3).random((30, 2))
    c = np.sqrt(((xy[:, None, :] - xy[None, :, :]) ** 2).sum(-1))
    runs = {ortools_path(c, 0, range(1, 30), time_limit_s=30, solution_limit=40).order
            for _ in range(2)}
    assert len(runs) == 1


def test_integer_costs_map_the_largest_arc_to_the_scale_target():
    """The largest arc becomes 10**9; a cost 1e-6 of it becomes 1000, not 0."""
    sub = np.array([[0.0, 2e-6], [2.0, 0.0]])
    scale = cost_scale(sub)
    assert scale == SCALE_TARGET / 2.0
    ints = integer_costs(sub, scale)
    assert ints.dtype == np.int64
    assert ints.tolist() == [[0, 1000], [SCALE_TARGET, 0]]


def test_open_path_uses_held_karp_up_to_the_cut_off_and_ortools_beyond():
    """With exact_max_nodes=3 a 3-node set is exact and a 5-node set goes to OR-Tools."""
    rng = np.random.default_rng(7)
    c = rng.uniform(1, 10, size=(6, 6))
    np.fill_diagonal(c, 0.0)
    small = open_path(c, 0, [1, 2, 3], exact_max_nodes=3)
    big = open_path(c, 0, [1, 2, 3, 4, 5], exact_max_nodes=3, time_limit_s=0.05)
    assert (small.method, small.optimal) == ("held-karp", True)
    assert (big.method, big.optimal) == ("or-tools", False)
    assert big.cost >= held_karp_path(c, 0, [1, 2, 3, 4, 5]).cost - 1e-9


# ---------------------------------------------------------------------- errors
@pytest.mark.parametrize(
    ("cost", "start", "nodes", "message"),
    [
        (np.zeros((2, 3)), 0, [1], "must be square"),
        (np.zeros((3, 3)), 3, [1], "start 3 is not a node index in 0..2"),
        (np.zeros((3, 3)), 0, [1, 5], "node 5 is not a node index"),
        (np.zeros((3, 3)), 0, [1, 1], "node 1 is listed twice"),
        (np.array([[0, -1.0], [1, 0]]), 0, [1], r"cost\[0, 1\] = -1.0"),
        (np.array([[0, np.nan], [1, 0]]), 0, [1], r"cost\[0, 1\] = nan"),
        (np.array([[0, np.inf], [1, 0]]), 0, [1], "no finite path"),
    ],
)
def test_malformed_or_impossible_path_problems_raise_a_clear_error(cost, start, nodes, message):
    """Each bad input names what is wrong and the value."""
    with pytest.raises(RoutingError, match=message):
        held_karp_path(cost, start, nodes)


def test_held_karp_refuses_node_sets_above_its_table_limit():
    """Above HELD_KARP_LIMIT nodes it raises before allocating the table."""
    n = HELD_KARP_LIMIT + 2
    with pytest.raises(RoutingError, match=f"Held–Karp on {n - 1} nodes"):
        held_karp_path(np.ones((n, n)), 0, range(1, n))


def test_unknown_method_and_bad_time_limit_are_rejected():
    """Option errors list what is accepted."""
    with pytest.raises(ValueError, match="expected one of auto, held-karp, or-tools"):
        open_path(GREEDY_TRAP, 0, [1], method="lkh")
    with pytest.raises(ValueError, match="time_limit_s=0"):
        ortools_path(GREEDY_TRAP, 0, [1, 2], time_limit_s=0)


def test_path_result_rejects_a_negative_cost():
    """A PathResult validates itself."""
    with pytest.raises(ValueError, match="not a non-negative number"):
        PathResult((0, 1), -1.0, "held-karp", True)


def test_path_result_says_runtime_s_and_keeps_the_old_name_deprecated():
    """Vocabulary: runtime_s, to_dict, a short repr; solve_time_s warns and still answers."""
    r = held_karp_path(np.array([[0, 1, 5], [1, 0, 1], [5, 1, 0]], dtype=float), 0, [1, 2])
    assert r.runtime_s >= 0
    assert r.to_dict() == {"order": [0, 1, 2], "cost": 2.0, "method": "held-karp",
                           "optimal": True, "runtime_s": r.runtime_s}
    assert repr(r).startswith("PathResult(cost=2, order=(0, 1, 2), method='held-karp', "
                              "optimal=True, runtime_s=")
    with pytest.warns(DeprecationWarning, match="use runtime_s"):
        assert r.solve_time_s == r.runtime_s
    with pytest.raises(ValueError, match="runtime_s -1 < 0"):
        PathResult((0,), 0.0, "x", True, -1)
