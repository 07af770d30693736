"""The walk-movement optimum: an independent exact recursion against `solve` and `optimal`."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt.exact.walk import solve_walk

PAPER = ["instances/paper/lab_incomplete.json", "instances/paper/lab.json",
         "instances/paper/basic.json", "instances/paper/exp.json"]


@pytest.mark.parametrize("path", PAPER)
def test_walk_optimum_equals_the_direct_optimum_on_the_paper_maps(path):
    """On the (non-metric) paper maps the walk optimum, computed by its own recursion, equals
    solve()'s direct optimum, and the re-planning `optimal` policy attains it under walk."""
    inst = sh_opt.read(path)
    walk = solve_walk(inst).expected_cost
    assert walk == pytest.approx(sh_opt.solve(inst).expected_cost, rel=1e-9)
    ev = sh_opt.evaluate(inst, "optimal", movement="walk").expected_cost
    assert ev == pytest.approx(walk, rel=1e-9)


def test_walk_optimum_bounds_every_policy_under_walk():
    """No registered policy does better than the walk optimum under walk (real lab map)."""
    inst = sh_opt.read("instances/paper/lab_incomplete.json")
    walk = solve_walk(inst).expected_cost
    for name in ["proximity", "probability", "prob-prox", "salesman", "bayes-open-loop"]:
        assert sh_opt.evaluate(inst, name, movement="walk").expected_cost >= walk - 1e-9


def test_walk_optimum_on_a_corridor_by_hand():
    """Corridor s - a - b (costs 1, 1), object at a (p=0.5) or b (0.5): walk to b passes a.

    Go to a (1): found with 0.5, else go on to b (1 more): E = 1 + 0.5 = 1.5. Going to b
    first passes a anyway under walk, the same 1.5."""
    inst = sh_opt.Instance.from_edges([("s", "a", 1.0), ("a", "b", 1.0)],
                                      {"x": {"a": 0.5, "b": 0.5}}, start="s")
    assert solve_walk(inst).expected_cost == pytest.approx(1.5)


@st.composite
def incomplete_maps(draw):
    n = draw(st.integers(3, 6))
    order = list(range(n))
    edges = {}
    for i in range(1, n):  # a random spanning tree keeps the map connected
        j = draw(st.integers(0, i - 1))
        edges[(j, i)] = draw(st.floats(0.5, 10.0))
    for i, j in itertools.combinations(order, 2):
        if (i, j) not in edges and draw(st.booleans()):
            edges[(i, j)] = draw(st.floats(0.5, 10.0))
    k = draw(st.integers(1, 3))
    objects = {}
    for o in range(k):
        nodes = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=3, unique=True))
        w = np.array(draw(st.lists(st.floats(0.1, 1.0), min_size=len(nodes),
                                   max_size=len(nodes))))
        objects[f"o{o}"] = {str(v): float(p) for v, p in zip(nodes, w / w.sum(), strict=True)}
    return sh_opt.Instance.from_edges(
        [(str(i), str(j), c) for (i, j), c in edges.items()], objects, start="0",
        nodes=[str(i) for i in order],
    )


@settings(max_examples=60, deadline=None)
@given(incomplete_maps())
def test_walk_optimum_equals_solve_and_optimal_on_random_incomplete_maps(inst):
    """Random incomplete maps: walk optimum == direct optimum == `optimal` run under walk."""
    walk = solve_walk(inst).expected_cost
    assert walk == pytest.approx(sh_opt.solve(inst).expected_cost, rel=1e-9, abs=1e-9)
    ev = sh_opt.evaluate(inst, "optimal", movement="walk").expected_cost
    assert ev == pytest.approx(walk, rel=1e-9, abs=1e-9)
