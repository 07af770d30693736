"""The bounding policies (salesman, offline-optimal) and the covering-path DP under them."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt import Instance, PolicyError, policies, run_hunt
from sh_opt.routing import (
    CoveringTooLargeError,
    PathResult,
    RoutingError,
    brute_force_covering_path,
    covering,
    covering_path,
    offline_optimal_cost,
    offline_optimal_path,
)


def detour() -> Instance:
    """Four nodes, metric, every triangle strict (so ``walk`` equals ``direct``)::

              s    1    2    3
        s     0    1    2  2.8
        1     1    0  1.5    2
        2     2  1.5    0    1
        3   2.8    2    1    0

    ``a``: node 1 or node 2 (0.5 each); ``b``: node 3 (1.0). Open paths from ``s`` through
    {1, 2, 3}: 1-2-3 = 3.5, 1-3-2 = 4, 2-1-3 = 5.5, 2-3-1 = 5, 3-1-2 = 6.3, 3-2-1 = 5.3.
    """
    m = [[0, 1, 2, 2.8], [1, 0, 1.5, 2], [2, 1.5, 0, 1], [2.8, 2, 1, 0]]
    return Instance.from_matrix(
        m, {"a": {"1": 0.5, "2": 0.5}, "b": {"3": 1.0}}, nodes=["s", "1", "2", "3"], name="detour"
    )


def hub() -> Instance:
    """Incomplete map: ``s - h`` 1, ``h - x`` 1, ``h - y`` 2, ``x - y`` 2.5; ``a``: x 0.6, y 0.4.

    Closure: s-x 2 and s-y 3 (both through the hub h), x-y 2.5 (the direct edge).
    """
    return Instance.from_edges(
        [("s", "h", 1.0), ("h", "x", 1.0), ("h", "y", 2.0), ("x", "y", 2.5)],
        {"a": {"x": 0.6, "y": 0.4}},
        start="s", nodes=["s", "h", "x", "y"], name="hub",
    )


def arrangements(inst: Instance):
    """Every arrangement with its prior probability."""
    for arr in itertools.product(*(range(len(o.placements)) for o in inst.objects)):
        p = math.prod(o.placements[j].prob for o, j in zip(inst.objects, arr, strict=True))
        yield arr, p


def expected_cost(inst: Instance, name: str, movement: str = "direct") -> float:
    """Exact expectation over the arrangements, each hunt run by ``run_hunt``."""
    pol = policies.get(name)
    pol.prepare(inst)
    return math.fsum(p * run_hunt(inst, pol, arr, movement).cost for arr, p in arrangements(inst))


# ---------------------------------------------------------------------- salesman by hand
@pytest.mark.parametrize("movement", ["direct", "walk"])
def test_salesman_follows_the_tour_without_skipping_zero_posterior_nodes(movement):
    """Tour s-1-2-3 (3.5). With ``a`` at 1 the node 2 has posterior 0 after the first visit,
    but the paper's salesman still goes there: both hunts cost 3.5 (skipping would give 3)."""
    inst = detour()
    pol = policies.get("salesman")
    pol.prepare(inst)
    assert pol.info()["tour"] == ["s", "1", "2", "3"]
    assert pol.info()["tour_cost"] == 3.5
    assert (pol.info()["method"], pol.info()["optimal"]) == ("held-karp", True)
    rec = run_hunt(inst, pol, (0, 0), movement)
    assert rec.path == (0, 1, 2, 3) and rec.cost == 3.5
    assert expected_cost(inst, "salesman", movement) == 3.5


def test_salesman_on_an_incomplete_map_by_hand():
    """Hub map: tour s-x-y (2 + 2.5 = 4.5, against s-y-x = 5.5); E = 0.6*2 + 0.4*4.5 = 3.0.
    Walking passes the hub h on the way to x, driving directly does not observe it."""
    inst = hub()
    assert expected_cost(inst, "salesman", "direct") == pytest.approx(3.0, rel=1e-12)
    assert expected_cost(inst, "salesman", "walk") == pytest.approx(3.0, rel=1e-12)
    pol = policies.get("salesman")
    pol.prepare(inst)
    assert run_hunt(inst, pol, (1,), "direct").path == (0, 2, 3)
    assert run_hunt(inst, pol, (1,), "walk").path == (0, 1, 2, 3)


def test_salesman_beyond_the_exact_cut_off_says_it_used_ortools():
    """exact_max_nodes=0 sends even 3 nodes to OR-Tools, which finds the same tour here."""
    inst = detour()
    pol = policies.get("salesman", exact_max_nodes=0, time_limit_s=5.0)  # 0.05 s: flaky
    pol.prepare(inst)
    info = pol.info()
    assert (info["method"], info["optimal"]) == ("or-tools", False)
    assert info["tour"] == ["s", "1", "2", "3"] and info["tour_cost"] == 3.5


def test_salesman_tour_leaves_out_the_start_even_with_an_object_there():
    """An object that may be at the start is seen for free; the tour covers the rest only."""
    inst = Instance.from_matrix(
        [[0, 1, 3], [1, 0, 1], [3, 1, 0]], {"a": {"s": 0.5, "2": 0.5}, "b": {"1": 1.0}},
        nodes=["s", "1", "2"],
    )
    pol = policies.get("salesman")
    pol.prepare(inst)
    assert pol.info()["tour"] == ["s", "1", "2"]
    # a at s: found at the start, then b at 1 (cost 1); a at 2: 1 then 2 (cost 2)
    assert expected_cost(inst, "salesman") == pytest.approx(1.5, rel=1e-12)


# ---------------------------------------------------------------------- offline by hand
@pytest.mark.parametrize("movement", ["direct", "walk"])
def test_offline_optimal_expected_cost_by_hand(movement):
    """Detour: a at 1 -> s-1-3 = 3 (s-3-1 = 4.8); a at 2 -> s-2-3 = 3 (s-3-2 = 3.8); E = 3."""
    inst = detour()
    assert offline_optimal_path(inst, (0, 0)).order == (0, 1, 3)
    assert offline_optimal_path(inst, (1, 0)).order == (0, 2, 3)
    assert expected_cost(inst, "offline-optimal", movement) == 3.0


def test_offline_optimal_on_an_incomplete_map_walks_through_the_hub():
    """Hub map: a at x costs 2, a at y costs 3; E = 0.6*2 + 0.4*3 = 2.4; walking passes h."""
    inst = hub()
    assert offline_optimal_cost(inst, (0,)) == 2.0
    assert offline_optimal_cost(inst, (1,)) == 3.0
    for movement in ("direct", "walk"):
        assert expected_cost(inst, "offline-optimal", movement) == pytest.approx(2.4, rel=1e-12)
    pol = policies.get("offline-optimal")
    pol.prepare(inst)
    assert run_hunt(inst, pol, (1,), "direct").path == (0, 3)
    assert run_hunt(inst, pol, (1,), "walk").path == (0, 1, 3)
    info = pol.info()
    assert info["optimal"] is True and info["arrangements_solved"] == 1
    assert info["method"] == "covering-dp"


def test_offline_optimal_uses_the_nearest_node_of_a_multi_node_placement():
    """Line s=0, 1, 2, 3 at x = 0, 1, 2, 5. ``a`` is visible from {1, 3} or from {3}; ``b``
    at 2. Arrangement (0, 0): s-1-2 = 2 (1 covers a). Arrangement (1, 0): s-2-3 = 5."""
    xs = np.array([0.0, 1.0, 2.0, 5.0])
    inst = Instance.from_matrix(
        np.abs(xs[:, None] - xs[None, :]),
        {"a": {("1", "3"): 0.7, "3": 0.3}, "b": {"2": 1.0}},
    )
    assert offline_optimal_path(inst, (0, 0)).order == (0, 1, 2)
    assert offline_optimal_cost(inst, (1, 0)) == 5.0
    assert offline_optimal_cost(inst, inst.arrangements or (0, 0)) == 2.0


def test_offline_optimal_cost_is_zero_when_everything_is_at_the_start():
    """Objects seen at the start need no travel: the path is the start alone."""
    inst = Instance.from_matrix([[0, 4], [4, 0]], {"a": {"0": 0.5, "1": 0.5}})
    r = offline_optimal_path(inst, (0,))
    assert (r.order, r.cost, r.method, r.optimal) == ((0,), 0.0, "covering-dp", True)


# ---------------------------------------------------------------------- DP vs brute force
@st.composite
def covering_problems(draw):
    """A metric closure of a random (asymmetric) matrix, a start and 1-4 random groups."""
    n = draw(st.integers(1, 6))
    vals = draw(st.lists(st.floats(0, 50, allow_nan=False), min_size=n * n, max_size=n * n))
    c = np.array(vals).reshape(n, n)
    np.fill_diagonal(c, 0.0)
    for k in range(n):  # Floyd–Warshall (csgraph would read a zero cost as "no edge")
        c = np.minimum(c, c[:, k, None] + c[None, k, :])
    groups = draw(
        st.lists(
            st.sets(st.integers(0, n - 1), min_size=1, max_size=3), min_size=1, max_size=4
        )
    )
    return c, draw(st.integers(0, n - 1)), groups


@settings(max_examples=150, deadline=None)
@given(covering_problems())
def test_covering_dp_equals_brute_force_over_node_sequences(problem):
    """The DP's cost is the least over every sequence of distinct candidate nodes."""
    c, start, groups = problem
    dp = covering_path(c, start, groups)
    bf = brute_force_covering_path(c, start, groups)
    assert math.isclose(dp.cost, bf.cost, rel_tol=1e-12, abs_tol=1e-9)
    assert all(set(g) & set(dp.order) for g in groups)
    assert dp.order[0] == start and dp.optimal


@st.composite
def small_hunts(draw):
    """Random Euclidean hunts: 2-5 nodes, 1-3 objects, 1-3 single-node placements each."""
    n = draw(st.integers(2, 5))
    xy = draw(st.lists(st.tuples(st.integers(0, 20), st.integers(0, 20)), min_size=n,
                       max_size=n, unique=True))
    objects = {}
    for k in range(draw(st.integers(1, 3))):
        locs = draw(st.lists(st.integers(0, n - 1), min_size=1, max_size=3, unique=True))
        w = draw(st.lists(st.integers(1, 5), min_size=len(locs), max_size=len(locs)))
        objects[f"o{k}"] = {str(v): wi / sum(w) for v, wi in zip(locs, w, strict=True)}
    return Instance.from_coords({str(i): p for i, p in enumerate(xy)}, objects)


@settings(max_examples=40, deadline=None)
@given(small_hunts())
def test_no_policy_beats_offline_optimal_on_any_arrangement(inst):
    """Perfect information is a lower bound for every hunt, both movements; and the
    salesman, which sees every support node eventually, never pays more than its tour."""
    prepared = {name: policies.get(name) for name in ("salesman", "proximity", "prob-prox")}
    for pol in prepared.values():
        pol.prepare(inst)
    tour = prepared["salesman"].info()["tour_cost"]
    for arr, _ in arrangements(inst):
        bound = offline_optimal_cost(inst, arr)
        for movement in ("direct", "walk"):
            for pol in prepared.values():
                assert run_hunt(inst, pol, arr, movement).cost >= bound - 1e-9
            assert run_hunt(inst, prepared["salesman"], arr, movement).cost <= tour + 1e-9


# ---------------------------------------------------------------------- hook and errors
def test_covering_dp_refuses_above_its_limit_and_names_the_sizes(monkeypatch):
    """2 groups x 2 candidates = 8 states > max_states=4: a clear, typed error."""
    monkeypatch.setattr(covering, "_SOLVERS", {})  # no fallback (sh_opt.tpp registers one)
    c = np.ones((3, 3)) - np.eye(3)
    with pytest.raises(CoveringTooLargeError, match=r"2\^2 x 2 = 8 states"):
        covering_path(c, 0, [{1}, {2}], max_states=4)


def test_registered_fallback_solver_replaces_the_dp_where_it_is_too_big(monkeypatch):
    """The hook for the TPP MILP: method 'auto' hands an over-limit problem to the fallback."""
    calls = []

    def fake(cost, start, groups, **options):
        calls.append((start, groups, options))
        return PathResult((start, 1, 2), 2.0, "fake", True)

    monkeypatch.setattr(covering, "_SOLVERS", {})
    covering.register_covering_solver("fake", fake)
    c = np.ones((3, 3)) - np.eye(3)
    r = covering_path(c, 0, [{1}, {2}], max_states=4, time_limit_s=3)
    assert r.method == "fake"
    assert calls == [(0, (frozenset({1}), frozenset({2})), {"time_limit_s": 3})]
    assert covering_path(c, 0, [{1}, {2}]).method == "covering-dp"  # within the limit
    with pytest.raises(CoveringTooLargeError):
        covering_path(c, 0, [{1}, {2}], method="dp", max_states=4)


def test_covering_rejects_empty_groups_and_unknown_methods():
    """An empty group can never be covered; an unknown method lists the known ones."""
    c = np.ones((3, 3)) - np.eye(3)
    with pytest.raises(RoutingError, match="group 1 has no node"):
        covering_path(c, 0, [{1}, set()])
    with pytest.raises(ValueError, match="expected one of auto, dp"):
        covering_path(c, 0, [{1}], method="lkh")


@pytest.mark.parametrize(
    ("arrangement", "message"),
    [((0,), r"1 placements, expected one per object \(2\)"),
     ((0, 5), "object 'b': placement index 5 is not in 0..0"),
     ((0.5, 0), "placement index 0.5 is not an integer")],
)
def test_invalid_arrangements_are_rejected(arrangement, message):
    """Wrong length, out-of-range or non-integer placement indices name the object."""
    with pytest.raises(RoutingError, match=message):
        offline_optimal_path(detour(), arrangement)


def test_offline_optimal_needs_prepare_and_reveal_before_choose():
    """Using the clairvoyant bound out of order is an error, not a silent guess."""
    inst = detour()
    pol = policies.get("offline-optimal")
    with pytest.raises(PolicyError, match="not prepared"):
        pol.reveal((0, 0))
    pol.prepare(inst)
    with pytest.raises(PolicyError, match="needs reveal"):
        pol.choose(sh_opt.Belief.prior(inst))
    with pytest.raises(PolicyError, match="placement index 3"):
        pol.reveal((3, 0))


def test_offline_optimal_refuses_before_the_hunt_when_the_dp_cannot_fit():
    """With a tiny table limit and no fallback, prepare() already raises. Worst case on the
    detour: both objects unseen at the start, one node each -> 2^2 x 2 = 8 states."""
    pol = policies.get("offline-optimal", method="dp", max_states=4)
    with pytest.raises(PolicyError, match=r"2\^2 x 2 = 8 states"):
        pol.prepare(detour())


def test_policy_settings_are_checked():
    """Out-of-range settings raise ValueError naming the setting."""
    with pytest.raises(ValueError, match="exact_max_nodes=99"):
        policies.get("salesman", exact_max_nodes=99)
    with pytest.raises(ValueError, match="time_limit_s=0"):
        policies.get("salesman", time_limit_s=0)
    with pytest.raises(ValueError, match="method='milp'"):
        policies.get("offline-optimal", method="milp")
    with pytest.raises(PolicyError, match="not prepared"):
        policies.get("salesman").choose(sh_opt.Belief.prior(detour()))


def test_salesman_drives_a_stepping_session_and_offline_optimal_cannot():
    """The salesman needs no hidden information; the clairvoyant bound is refused."""
    inst = detour()
    s = sh_opt.start(inst, "salesman")
    s.observe("s", [])
    assert s.next_node() == "1"
    s.observe("1", ["a"])
    assert s.next_node() == "2"  # posterior 0 there, but it is the next tour node
    with pytest.raises(sh_opt.ObservationError, match="needs the hidden arrangement"):
        sh_opt.start(inst, "offline-optimal")


def test_salesman_beyond_held_karp_gives_the_same_tour_every_time():
    """Above the exact cut-off the default OR-Tools stop is a solution count, not wall time,
    so two prepares give the same tour (results do not depend on the machine's speed)."""
    rng = np.random.default_rng(7)
    n = 24
    xy = rng.random((n, 2)) * 1000
    coords = {str(i): (float(x), float(y)) for i, (x, y) in enumerate(xy)}
    objects = {f"o{k}": {str(1 + 3 * k + j): 1 / 3 for j in range(3)} for k in range(7)}
    inst = Instance.from_coords(coords, objects)
    tours = []
    for _ in range(2):
        pol = policies.get("salesman")
        pol.prepare(inst)
        assert pol.info()["method"] == "or-tools"
        tours.append(pol.info()["tour"])
    assert tours[0] == tours[1]
    assert len(tours[0]) == len(inst.support) + 1


# ---------------------------------------------------------------------- sh_opt.bound
from test_optimal import brute_force_optimum, expected_offline, tiny_instances  # noqa: E402

from sh_opt.exact.bound import BOUND_METHODS, BoundResult  # noqa: E402
from sh_opt.exact.solve import SearchConfig  # noqa: E402
from sh_opt.status import SolveStatus  # noqa: E402


@settings(max_examples=40, deadline=None)
@given(tiny_instances(max_nodes=6, max_objects=4), st.sampled_from([0, 1, 3, 30, None]),
       st.sampled_from([0, 2, None]))
def test_every_bound_is_at_most_the_brute_force_optimum(inst, max_states, k):
    """Every method's value, and the reported bound, are at most the optimum (brute force);
    certified bounds carry no interval; an unlimited search proves the optimum itself."""
    opt = brute_force_optimum(inst)
    config = SearchConfig(max_table_entries=0 if k == 0 else None, max_table_k=k)
    res = sh_opt.bound(inst, time_limit=None, max_states=max_states, config=config)
    assert isinstance(res, BoundResult) and res.method in BOUND_METHODS
    for name, value in res.bounds.items():
        assert value <= opt * (1 + 1e-9) + 1e-12, name
    assert res.lower_bound == max(res.bounds.values())
    assert not res.sampled and res.ci95_low is None and res.ci95_high is None
    if max_states is None:
        assert res.status is SolveStatus.OPTIMAL
        assert res.lower_bound == pytest.approx(opt, rel=1e-9, abs=1e-12)
    # the closed-form perfect-information value is the enumerated expected offline cost
    if "perfect-information" in res.bounds:
        assert res.bounds["perfect-information"] == pytest.approx(expected_offline(inst),
                                                                  rel=1e-9, abs=1e-12)


def test_bound_under_limits_says_which_and_stays_certified():
    """time_limit=0 and an expansion budget stop the search with their status; the bound is
    still at most the optimum and at least the perfect-information bound."""
    inst = sh_opt.generate(16, n_objects=5, min_locations=3, max_locations=3, seed=0,
                           exclude_start=True, disjoint=True)
    opt = sh_opt.solve(inst).expected_cost
    for kwargs, status in (({"time_limit": 0}, SolveStatus.TIME_LIMIT),
                           ({"time_limit": None, "max_states": 2}, SolveStatus.STATE_LIMIT),
                           ({"time_limit": 60, "max_memory_bytes": 0},
                            SolveStatus.MEMORY_LIMIT)):
        res = sh_opt.bound(inst, config=SearchConfig(max_table_entries=0), **kwargs)
        assert res.status is status, kwargs
        assert res.bounds["perfect-information"] <= res.lower_bound <= opt * (1 + 1e-9)
    assert sh_opt.bound(inst, time_limit=60).lower_bound == pytest.approx(opt, rel=1e-9)


def test_bound_with_tables_closes_more_than_perfect_information_at_18_support():
    """6 objects x 3 (18 support nodes): the bound is the proved optimum, well above the
    perfect-information bound."""
    inst = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, seed=2,
                           exclude_start=True, disjoint=True)
    res = sh_opt.bound(inst, time_limit=120)
    assert res.status is SolveStatus.OPTIMAL and res.method == "search"
    assert res.lower_bound > 1.1 * res.bounds["perfect-information"]


def test_bound_beyond_the_solver_is_closed_form_or_sampled():
    """An instance with more state bits than the solver has: certified pair/distance bounds,
    and a sampled perfect-information estimate that says so, with its interval."""
    inst = sh_opt.generate(57, n_objects=8, min_locations=7, max_locations=7, seed=1,
                           exclude_start=True, disjoint=True)
    res = sh_opt.bound(inst, time_limit=20, n_samples=40, seed=3)
    assert {"pair", "distance"} <= set(res.bounds)
    assert res.status is SolveStatus.FEASIBLE
    assert res.sampled  # 7**8 arrangements: sampled, above the closed-form bounds
    if res.sampled:
        assert res.method == "perfect-information-sampled"
        assert res.ci95_low <= res.lower_bound <= res.ci95_high and res.n_samples >= 2
        assert res.lower_bound >= res.bounds["pair"]
    again = sh_opt.bound(inst, time_limit=20, n_samples=40, seed=3)
    assert again.lower_bound == res.lower_bound  # seeded
    d = res.to_dict()
    assert d["sampled"] == res.sampled and d["method"] == res.method
    assert "BoundResult(" in repr(res) and len(repr(res)) < 200


def test_bound_result_refuses_inconsistent_fields():
    with pytest.raises(ValueError, match="confidence interval"):
        BoundResult("x", 1.0, "search", 0.1, SolveStatus.OPTIMAL, sampled=True)
    with pytest.raises(ValueError, match="method"):
        BoundResult("x", 1.0, "magic", 0.1, SolveStatus.OPTIMAL)
    with pytest.raises(ValueError, match="finite"):
        BoundResult("x", math.nan, "search", 0.1, SolveStatus.OPTIMAL)
    with pytest.raises(ValueError, match="time_limit"):
        sh_opt.bound(detour(), time_limit=-1)
    with pytest.raises(ValueError, match="movement"):
        sh_opt.bound(detour(), movement="fly")


def test_cli_bound_json_out_and_errors(tmp_path, capsys):
    """sh-opt bound: one JSON line per instance, --out writes the same lines, a missing file
    exits 2 with one line naming it and writes nothing."""
    import json

    from sh_opt.cli import main

    path = tmp_path / "detour.json"
    sh_opt.write(detour(), path)
    out = tmp_path / "bounds.jsonl"
    assert main(["bound", str(path), "--time-limit", "10", "--json", "--out", str(out)]) == 0
    printed = [json.loads(line) for line in capsys.readouterr().out.splitlines()]
    written = [json.loads(line) for line in out.read_text().splitlines()]
    assert printed == written and len(printed) == 1
    rec = printed[0]
    assert rec["lower_bound"] == pytest.approx(brute_force_optimum(detour()))
    assert rec["status"] == "optimal" and rec["method"] == "search" and rec["ci95_low"] is None
    assert main(["bound", str(tmp_path)]) == 0
    assert "detour: lower bound" in capsys.readouterr().out
    missing = tmp_path / "nope.json"
    out2 = tmp_path / "b2.jsonl"
    assert main(["bound", str(missing), "--out", str(out2)]) == 2
    err = capsys.readouterr().err
    assert "no such file" in err and "nope.json" in err and len(err.splitlines()) == 1
    assert not out2.exists()
