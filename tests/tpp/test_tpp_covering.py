"""Covering path (offline optimum) as a zero-price TPP: by hand, brute force, DP, policy."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest
from _paths import TPPLIB

from sh_opt.policies import get
from sh_opt.routing import brute_force_covering_path, covering_fallback
from sh_opt.routing import covering_path as dp_covering_path
from sh_opt.routing.covering import arrangement_groups
from sh_opt.simulate import sample_arrangements
from sh_opt.tpp import SolveStatus, covering_path, read_tpp, to_hunt

DATA = Path(__file__).parents[1] / "data" / "tpp"


def _line(n: int) -> np.ndarray:
    x = np.arange(n, dtype=float)
    return np.abs(x[:, None] - x[None, :])


def test_line_by_hand_open_and_closed():
    """Nodes 0..3 on a line, groups {3} and {1}: open 0-1-3 costs 3, closed tour costs 6."""
    c = _line(4)
    r = covering_path(c, 0, [{3}, {1}])
    assert r.order == (0, 1, 3) and r.cost == 3 and r.status == SolveStatus.OPTIMAL
    assert covering_path(c, 0, [{3}, {1}], open=False).cost == 6


def test_a_group_with_several_nodes_needs_only_one_and_the_start_is_free():
    """Groups {1,3}, {2}, {0}: visiting 1 then 2 (cost 2) covers all; {0} is the start."""
    r = covering_path(_line(4), 0, [{1, 3}, {2}, {0}])
    assert r.order == (0, 1, 2) and r.cost == 2
    assert covering_path(_line(4), 2, [{2}]).order == (2,)


def _metric(rng: np.random.Generator, n: int) -> np.ndarray:
    xy = rng.integers(0, 50, (n, 2)).astype(float)
    c = np.floor(np.sqrt(((xy[:, None] - xy[None]) ** 2).sum(-1)))
    for k in range(n):  # metric closure of the truncated distances
        c = np.minimum(c, c[:, [k]] + c[[k], :])
    return c


def _closed_brute_force(c, start, groups):
    cand = sorted(set().union(*groups) - {start})
    best = math.inf
    for r in range(len(cand) + 1):
        for seq in itertools.permutations(cand, r):
            if all(g & ({start} | set(seq)) for g in groups):
                order = (start, *seq, start)
                best = min(best, sum(c[a, b] for a, b in itertools.pairwise(order)))
    return best


def test_matches_brute_force_on_random_small_cases():
    """40 random cases (3-7 nodes, 1-4 groups of 1-2 nodes): open and closed = enumeration."""
    rng = np.random.default_rng(5)
    for _ in range(40):
        n = int(rng.integers(3, 8))
        c = _metric(rng, n)
        groups = [frozenset(rng.choice(n, int(rng.integers(1, 3)), replace=False).tolist())
                  for _ in range(int(rng.integers(1, 5)))]
        start = int(rng.integers(0, n))
        assert covering_path(c, start, groups).cost == pytest.approx(
            brute_force_covering_path(c, start, groups).cost)
        assert covering_path(c, start, groups, open=False).cost == pytest.approx(
            _closed_brute_force(c, start, groups))


def test_matches_the_exact_dp_on_medium_cases():
    """12 groups of 1-3 nodes on 25 nodes: the MILP equals the covering DP of sh_opt.routing."""
    rng = np.random.default_rng(8)
    for _ in range(4):
        c = _metric(rng, 25)
        groups = [frozenset(rng.choice(np.arange(1, 25), int(rng.integers(1, 4)),
                                       replace=False).tolist()) for _ in range(12)]
        milp = covering_path(c, 0, groups)
        dp = dp_covering_path(c, 0, groups, method="dp")
        assert milp.optimal and milp.cost == pytest.approx(dp.cost)
        assert all(g & set(milp.order) for g in groups)


def test_rejects_asymmetric_costs_and_empty_groups():
    """The symmetric formulation refuses a one-way map; an empty group is never covered."""
    c = _line(3)
    c[0, 2] = 5.0
    with pytest.raises(ValueError, match="symmetric"):
        covering_path(c, 0, [{2}])
    with pytest.raises(ValueError, match="group 1 has no node"):
        covering_path(_line(3), 0, [{1}, set()])


def test_routing_hook_reports_a_one_way_map_as_a_routing_error():
    """Through sh_opt.routing (as offline-optimal calls it) the refusal is a RoutingError, so
    the policy names itself in the message instead of leaking a bare ValueError."""
    from sh_opt.routing import RoutingError

    c = _line(3)
    c[0, 2] = 5.0
    with pytest.raises(RoutingError, match="covering solver 'tpp-milp': .*symmetric"):
        dp_covering_path(c, 0, [{2}], method="tpp-milp")


def test_time_limit_gives_a_covering_route_and_a_certified_bound():
    """A 60-group TSP path stopped early still covers every group with bound <= cost."""
    rng = np.random.default_rng(2)
    c = _metric(rng, 61)
    groups = [frozenset({v}) for v in range(1, 61)]
    r = covering_path(c, 0, groups, time_limit=0.3)
    assert set(r.order) == set(range(61)) and r.lower_bound <= r.cost + 1e-9
    assert r.status in (SolveStatus.TIME_LIMIT, SolveStatus.OPTIMAL)


def test_offline_optimal_policy_falls_back_to_the_milp_on_a_large_hunt():
    """30 objects on a 50-node converted hunt: the DP would need 2^30 states, so the policy
    uses the registered TPP MILP, exactly; the hunt it drives costs that path."""
    from sh_opt.hunt import run_hunt

    assert covering_fallback() == "tpp-milp"
    path = TPPLIB / "EEuclideo.50.50.1.tpp"
    if not path.exists():
        pytest.skip("shared TPPLIB files not present")
    hunt = to_hunt(read_tpp(path), products=30, seed=1)
    pol = get("offline-optimal")
    pol.prepare(hunt)
    arr = tuple(int(j) for j in sample_arrangements(hunt, 1, seed=3)[0])
    res = pol.path(arr)
    assert res.method == "tpp-milp" and res.optimal
    groups = arrangement_groups(hunt, arr)
    assert all(g & set(res.order) for g in groups)
    pol.reveal(arr)
    assert run_hunt(hunt, pol, arr).cost == pytest.approx(res.cost)
