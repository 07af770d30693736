"""TPP branch-and-cut: hand-computed optima, brute force, published TPPLIB optima, time limits."""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np
import pytest

from sh_opt.tpp import SolveStatus, TPPInstance, read_tpp, solve

DATA = Path(__file__).parents[1] / "data" / "tpp"
from _paths import TPPLIB as SHARED  # noqa: E402


@pytest.mark.parametrize(
    ("name", "open_path", "objective", "routing", "tour"),
    [
        # closed: depot -> 3 -> depot (6 + 6), buy p1 at 2 and p2 at 3 = 17
        ("tiny", False, 17, 12, (0, 2)),
        # open: depot -> 3 (6) + 5 = 11
        ("tiny", True, 11, 6, (0, 2)),
        # capacitated: p1 needs 3 units: markets 2 (2 at 1) and 4 (1 at 2), p2 at 0 in 4
        ("tiny_cap", False, 20, 16, None),
        ("tiny_cap", True, 13, 9, (0, 1, 3)),
    ],
)
def test_hand_computed_optimum(name, open_path, objective, routing, tour):
    """The 4-node files solve to their hand-computed optima (see the comments)."""
    res = solve(read_tpp(DATA / f"{name}.tpp"), open_path=open_path)
    assert res.status == SolveStatus.OPTIMAL
    assert res.cost == objective and res.lower_bound == objective
    assert res.routing_cost == routing and res.gap == 0
    if tour is not None:
        assert res.tour == tour


def _random_tpp(rng: np.random.Generator, n: int, k: int, cap: bool) -> TPPInstance:
    xy = rng.integers(0, 60, (n, 2)).astype(float)
    price = np.full((n, k), np.inf)
    qty = np.zeros((n, k), dtype=np.int64)
    for i in range(1, n):
        for p in range(k):
            if rng.random() < 0.6:
                price[i, p] = float(rng.integers(0, 12))
                qty[i, p] = int(rng.integers(1, 5)) if cap else 1
    for p in range(k):  # make every product offered somewhere
        if qty[:, p].sum() == 0:
            i = int(rng.integers(1, n))
            price[i, p], qty[i, p] = 3.0, 2 if cap else 1
    demand = np.array(
        [max(1, int(qty[:, p].sum() * rng.uniform(0.3, 0.9))) if cap else 1 for p in range(k)]
    )
    return TPPInstance("rnd", xy, 0, price, qty, demand, "floor")


def _brute_force(t: TPPInstance, open_path: bool) -> float:
    best = math.inf
    markets = range(1, t.n_nodes)
    for r in range(1, t.n_nodes):
        for subset in itertools.combinations(markets, r):
            try:
                buy = t.purchase_cost(subset)
            except ValueError:
                continue
            for perm in itertools.permutations(subset):
                best = min(best, buy + t.tour_cost((0, *perm), closed=not open_path))
    return best


def test_greedy_purchase_equals_the_purchase_lp_optimum():
    """The brute force below prices subsets with the greedy rule; check the rule itself against
    scipy's LP ``min p.z, sum z = d, 0 <= z <= q`` (integral here) on 60 random Class 4 subsets,
    price ties and zero prices included."""
    from scipy.optimize import linprog

    rng = np.random.default_rng(12)
    for _ in range(60):
        t = _random_tpp(rng, int(rng.integers(3, 8)), int(rng.integers(1, 4)), True)
        subset = [v for v in range(1, t.n_nodes) if rng.random() < 0.7]
        lp, feasible = 0.0, True
        for p in range(t.n_products):
            idx = [i for i in subset if t.quantity[i, p] > 0]
            if t.quantity[idx, p].sum() < t.demand[p]:
                feasible = False
                break
            res = linprog(t.price[idx, p], A_eq=np.ones((1, len(idx))), b_eq=[t.demand[p]],
                          bounds=[(0, q) for q in t.quantity[idx, p]], method="highs")
            lp += res.fun
        if not feasible:
            with pytest.raises(ValueError, match="unbought"):
                t.purchase_cost(subset)
            continue
        assert t.purchase_cost(subset) == pytest.approx(lp, abs=1e-9)
        assert sum(u for (_, p), u in t.purchases(subset).items() if p == 0) == t.demand[0]


@pytest.mark.parametrize("cap", [False, True])
@pytest.mark.parametrize("open_path", [False, True])
def test_branch_and_cut_matches_brute_force(cap, open_path):
    """On 12 random 5-7 node instances (floor distances, non-metric) B&C = full enumeration."""
    rng = np.random.default_rng(7 + 2 * cap + open_path)
    for _ in range(12):
        t = _random_tpp(rng, int(rng.integers(5, 8)), int(rng.integers(1, 5)), cap)
        res = solve(t, open_path=open_path)
        assert res.status == SolveStatus.OPTIMAL
        assert res.cost == pytest.approx(_brute_force(t, open_path))
        assert res.cost == pytest.approx(
            t.tour_cost(res.tour, closed=not open_path) + t.purchase_cost(res.tour)
        )


# published optimum (Baseline_*.csv), all below a few seconds here
PUBLISHED = [
    ("EEuclideo.50.50.1", 1856),
    ("EEuclideo.50.50.2", 1070),
    ("EEuclideo.50.50.4", 1394),
    ("EEuclideo.50.50.5", 1536),
    ("CapEuclideo.50.50.1.1", 46794),
    ("CapEuclideo.50.50.5.1", 17980),
    ("CapEuclideo.50.50.95.2", 1758),
    ("CapEuclideo.50.50.99.2", 1305),
]


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
@pytest.mark.parametrize(("name", "opt"), PUBLISHED, ids=[p[0] for p in PUBLISHED])
def test_published_optimum_is_reproduced(name, opt):
    """Our proven optimum equals TPPLIB's OPT under truncated Euclidean distances."""
    t = read_tpp(SHARED / f"{name}.tpp")
    res = solve(t)
    assert res.status == SolveStatus.OPTIMAL
    assert res.cost == opt and res.lower_bound == opt
    assert res.tour[0] == 0 and len(set(res.tour)) == len(res.tour)
    assert res.cost == t.tour_cost(res.tour) + t.purchase_cost(res.tour)


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_nint_distances_change_the_optimum():
    """EEuclideo.50.50.2 under TSPLIB nint rounding: 1073 (floor gives the published 1070)."""
    res = solve(read_tpp(SHARED / "EEuclideo.50.50.2.tpp", distance="nint"))
    assert res.status == SolveStatus.OPTIMAL and res.cost == 1073


@pytest.mark.skipif(not SHARED.is_dir(), reason="shared TPPLIB files not present")
def test_time_limit_returns_a_feasible_tour_and_a_valid_bound():
    """EEuclideo.50.50.3 (OPT 1553) stopped after 0.5 s: lower bound <= 1553 <= objective."""
    t = read_tpp(SHARED / "EEuclideo.50.50.3.tpp")
    res = solve(t, time_limit=0.5)
    assert res.status in (SolveStatus.TIME_LIMIT, SolveStatus.OPTIMAL)
    assert res.lower_bound <= 1553 <= res.cost
    assert res.cost == t.tour_cost(res.tour) + t.purchase_cost(res.tour)
    assert 0 <= res.gap < 1


def test_bad_time_limit_is_rejected():
    """A non-positive time limit is a ValueError naming the value."""
    with pytest.raises(ValueError, match="time_limit=0 not understood"):
        solve(read_tpp(DATA / "tiny.tpp"), time_limit=0)


def test_no_demand_gives_the_empty_tour():
    """With every demand 0 the depot alone is optimal at cost 0."""
    t = read_tpp(DATA / "tiny.tpp")
    t0 = TPPInstance("z", t.coords.copy(), 0, t.price.copy(), t.quantity.copy(),
                     np.zeros(2, dtype=np.int64))
    res = solve(t0)
    assert res.tour == (0,) and res.cost == 0 and res.status == SolveStatus.OPTIMAL


def test_time_limit_before_any_lp_still_gives_a_finite_bound():
    """Stopped after 1 ms (before the first LP) on a 60-node instance, the bound is the cheapest
    purchase with every market open (routing >= 0), not -inf, and the JSON is strict."""
    import json

    from sh_opt.tpp import random_tpp

    t = random_tpp(60, 30, seed=4)
    res = solve(t, time_limit=1e-3)
    purchase_only = t.purchase_cost(range(t.n_nodes))
    assert res.status == SolveStatus.TIME_LIMIT
    assert res.lower_bound == purchase_only <= res.cost
    assert res.gap < 1
    json.dumps(res.to_dict(), allow_nan=False)


@pytest.mark.parametrize("closed", [True, False])
def test_incumbent_route_is_a_local_optimum_of_single_node_moves(closed):
    """improve_route visits every node once from nodes[0], and no move of one node to another
    position shortens it (checked by trying every move), on 20 random 3-12 node floor maps."""
    from sh_opt.tpp import distance_matrix
    from sh_opt.tpp._tour import improve_route, route_length

    rng = np.random.default_rng(3)
    for _ in range(20):
        n = int(rng.integers(3, 13))
        d = distance_matrix(rng.integers(0, 100, (n, 2)), "floor")
        route = improve_route(list(range(n)), d, closed)
        assert route[0] == 0 and sorted(route) == list(range(n))
        length = route_length(route, d, closed)
        for i in range(1, n):
            rest = route[:i] + route[i + 1 :]
            for k in range(1, n):
                moved = rest[:k] + [route[i]] + rest[k:]
                assert route_length(moved, d, closed) >= length - 1e-9


# --------------------------------------------------------------------------- cut validity
from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402


def _feasible_points(t: TPPInstance, open_path: bool, model) -> list[np.ndarray]:
    """The (x, y) column vector of EVERY feasible tour of a tiny TPP (each visited set that
    can supply the demand, every visiting order), built with the model's own layout."""
    from sh_opt.tpp._tour import PurchaseTable

    table = PurchaseTable(t.price, t.quantity, t.demand)
    out = []
    markets = range(1, t.n_nodes)
    for r in range(0, t.n_nodes):
        for subset in itertools.combinations(markets, r):
            mask = np.zeros(t.n_nodes, bool)
            mask[[0, *subset]] = True
            plan = table.plan(mask)
            if plan is None:
                continue
            for perm in itertools.permutations(subset):
                if not open_path and len(perm) > 1 and perm[0] > perm[-1]:
                    continue  # a closed tour and its reverse have the same edges
                out.append(model.start_vector([0, *perm], plan)[: model.zoff])
    return out


@st.composite
def tiny_tpps(draw):
    n = draw(st.integers(3, 6))
    k = draw(st.integers(1, 3))
    cap = draw(st.booleans())
    seed = draw(st.integers(0, 2**31 - 1))
    return _random_tpp(np.random.default_rng(seed), n, k, cap), draw(st.booleans()), seed


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tiny_tpps())
def test_every_cut_family_is_valid_for_every_feasible_tour(case):
    """Every cut the separation adds (link, gsec, conn, cover; on random fractional points, on
    random 0/1 points and on the LP points of the root loop) holds at every feasible tour of
    random 3-6 node TPPs (capacitated or not, closed or open), so none cuts off an optimum."""
    from sh_opt.tpp._formulation import Model

    t, open_path, seed = case
    m = Model(t.dist, 0, t.price, t.quantity, t.demand, open_path)
    m.record = []
    rng = np.random.default_rng(seed)
    for _ in range(6):
        x = rng.random(m.ne) * (rng.random(m.ne) < 0.6)
        y = np.clip(rng.random(m.n) + 0.2, 0, 1)
        y[0] = 1.0
        m.separate(x, y, integral=False)
        xb = (rng.random(m.ne) < 0.3).astype(float)
        yb = np.zeros(m.n)
        yb[m.ei[xb > 0]] = 1.0
        yb[m.ej[xb > 0]] = 1.0
        yb[0] = 1.0
        m.separate(xb, yb, integral=True)
    for _ in range(10):  # the root loop's LP points
        m.h.run()
        col = np.asarray(m.h.getSolution().col_value)
        x, y, _ = m.split(col)
        if m.separate(x, y, integral=False) == 0:
            break
    points = _feasible_points(t, open_path, m)
    assert points, "the generator makes every product available"
    families = {fam for fam, _ in m.record}
    for fam, (lo, hi, idx, val) in m.record:
        for col in points:
            act = float(np.dot(col[idx], val))
            assert lo - 1e-9 <= act <= hi + 1e-9, (fam, lo, act, hi)
    assert families <= {"link", "gsec", "conn", "cover"}


def test_the_cut_families_are_all_exercised_on_a_capacitated_file():
    """CapEuclideo.50.50.95.2 (uncapacitated-like, small demands) and a random capacitated
    instance: the root loop adds cuts of every family, so the validity test above is not
    vacuous for any of them."""
    from sh_opt.tpp import random_tpp

    counts = {"link": 0, "gsec": 0, "conn": 0, "cover": 0}
    for seed in range(4):
        t = _random_tpp(np.random.default_rng(100 + seed), 9, 4, True)
        res = solve(t)
        assert res.status == SolveStatus.OPTIMAL
        for k in counts:
            counts[k] += res.cut_counts[k]
    res = solve(random_tpp(25, 10, seed=3))
    for k in counts:
        counts[k] += res.cut_counts[k]
    assert all(v > 0 for v in counts.values()), counts


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tiny_tpps())
def test_optimum_equals_brute_force_property(case):
    """Hypothesis: on random 3-6 node TPPs the proven optimum equals full enumeration (every
    cut, the reduced-cost fixing and the cutoff included), and the tour costs what it says."""
    t, open_path, _ = case
    res = solve(t, open_path=open_path)
    assert res.status == SolveStatus.OPTIMAL
    assert res.cost == pytest.approx(_brute_force(t, open_path))
    assert res.lower_bound == res.cost
    assert res.cost == pytest.approx(
        t.tour_cost(res.tour, closed=not open_path) + t.purchase_cost(res.tour))


def test_min_cover_is_the_least_y_cover():
    """The knapsack DP of the cover separation returns, for a capacitated product, the market
    set of least y whose complement cannot supply the demand (checked by enumeration)."""
    from sh_opt.tpp._formulation import Model

    rng = np.random.default_rng(5)
    for _ in range(30):
        t = _random_tpp(rng, 7, 2, True)
        m = Model(t.dist, 0, t.price, t.quantity, t.demand, False)
        y = rng.random(t.n_nodes)
        for k in range(t.n_products):
            mask = m._min_cover(k, y)
            u = m.u[:, k]
            markets = np.flatnonzero(u > 0)
            best = math.inf
            for r in range(len(markets) + 1):
                for c in itertools.combinations(markets, r):
                    if u.sum() - u[list(c)].sum() < t.demand[k]:
                        best = min(best, y[list(c)].sum())
            assert mask is not None
            assert u.sum() - u[mask].sum() < t.demand[k]
            assert y[mask].sum() == pytest.approx(best)


# --------------------------------------------------------------------------- limits
def test_time_limit_holds_on_250_nodes():
    """A 0.5 s limit on a 250-node, 50-product instance returns within generous margins
    (runtime_s < 2.5 s, wall < 3.5 s; the old loop took 1 s), with a valid certificate."""
    import time

    from sh_opt.tpp import random_tpp

    t = random_tpp(250, 50, seed=11)
    t0 = time.perf_counter()
    res = solve(t, time_limit=0.5)
    wall = time.perf_counter() - t0
    assert res.runtime_s < 2.5 and wall < 3.5, (res.runtime_s, wall)
    assert res.status in (SolveStatus.TIME_LIMIT, SolveStatus.OPTIMAL)
    assert res.lower_bound <= res.cost
    assert res.cost == pytest.approx(t.tour_cost(res.tour) + t.purchase_cost(res.tour))


def test_incumbent_never_gets_worse():
    """Within a run the incumbent history strictly decreases and ends at the returned cost;
    across runs, more time (0.3 s -> 3 s, then unlimited) never returns a worse tour."""
    from sh_opt.tpp import random_tpp

    t = random_tpp(60, 30, seed=8)
    costs = []
    for limit in (0.3, 3.0, None):
        res = solve(t, time_limit=limit)
        hist = [c for _, c in res.history]
        assert hist and all(b < a for a, b in zip(hist, hist[1:], strict=False))
        assert hist[-1] == pytest.approx(res.cost)
        assert all(0 <= s <= res.runtime_s + 1e-6 for s, _ in res.history)
        costs.append(res.cost)
    assert costs[0] >= costs[1] >= costs[2]
    assert res.status == SolveStatus.OPTIMAL


def _huge_file(path: Path, n: int) -> None:
    """A TPPLIB file with one coordinate of 1e20 (issue 8: or-opt looped on rounding noise)."""
    rng = np.random.default_rng(1)
    lines = ["NAME : huge", "TYPE : TPP", "COMMENT : one coordinate 1e20", f"DIMENSION : {n}",
             "EDGE_WEIGHT_TYPE : EUC_2D", "DISPLAY_DATA_TYPE : COORD_DISPLAY",
             "NODE_COORD_SECTION :"]
    for i in range(n):
        x, y = (int(v) for v in rng.integers(0, 1000, 2))
        lines.append(f"{i + 1} {'1e20' if i == 3 else x} {y}")
    lines += ["DEMAND_SECTION :", "4"] + [f"{p + 1} 1" for p in range(4)]
    lines += ["OFFER_SECTION :", "1 0"]
    for i in range(1, n):
        offers = [(p + 1, int(rng.integers(1, 10))) for p in range(4)
                  if rng.random() < 0.5 or i == 3]
        lines.append(f"{i + 1} {len(offers)} " + "  ".join(f"{p} {c} 1" for p, c in offers))
    path.write_text("\n".join(lines + ["EOF"]) + "\n")


def test_a_coordinate_of_1e20_returns_within_the_limit(tmp_path, capsys):
    """``sh-opt tpp solve --time-limit 10`` on a 60-node file with a coordinate of 1e20
    returns within the limit (margin 5 s) with a tour and a bound not above its cost."""
    import json
    import time

    from sh_opt.cli import main

    f = tmp_path / "huge.tpp"
    _huge_file(f, 60)
    t0 = time.perf_counter()
    assert main(["tpp", "solve", "--time-limit", "10", "--json", str(f)]) == 0
    assert time.perf_counter() - t0 < 15
    row = json.loads(capsys.readouterr().out)
    assert row["status"] in ("optimal", "time-limit")
    assert row["lower_bound"] <= row["cost"] and row["tour"][0] == 0


def test_local_search_terminates_on_rounding_noise():
    """2-opt/or-opt on a map with one point at 1e20: terminates (no deadline needed) with a
    permutation, and no single-node move improves it by more than the relative tolerance."""
    from sh_opt.tpp import distance_matrix
    from sh_opt.tpp._tour import REL_TOL, improve_route, route_length

    rng = np.random.default_rng(2)
    xy = rng.integers(0, 1000, (40, 2)).astype(float)
    xy[5, 0] = 1e20
    d = distance_matrix(xy, "floor")
    for closed in (True, False):
        route = improve_route(list(range(40)), d, closed)
        assert sorted(route) == list(range(40)) and route[0] == 0
        length = route_length(route, d, closed)
        for i in range(1, 40, 7):
            rest = route[:i] + route[i + 1 :]
            for k in range(1, 40):
                moved = rest[:k] + [route[i]] + rest[k:]
                assert route_length(moved, d, closed) >= length * (1 - 4 * REL_TOL)


# --------------------------------------------------------------------------- vocabulary
def test_result_speaks_the_vocabulary():
    """TPPResult: the one SolveStatus, ``cost``/``runtime_s`` with deprecated aliases that
    warn, ``to_dict`` with those names (strict JSON), a short repr."""
    import json

    import sh_opt.status
    import sh_opt.tpp

    assert sh_opt.tpp.SolveStatus is sh_opt.status.SolveStatus
    res = solve(read_tpp(DATA / "tiny.tpp"))
    d = res.to_dict()
    assert d["cost"] == 17 and d["status"] == "optimal" and d["runtime_s"] == res.runtime_s
    assert "objective" not in d and "solve_time_s" not in d
    json.dumps(d, allow_nan=False)
    with pytest.warns(DeprecationWarning, match="cost"):
        assert res.objective == 17
    with pytest.warns(DeprecationWarning, match="runtime_s"):
        assert res.solve_time_s == res.runtime_s
    r = repr(res)
    assert r.startswith("TPPResult('tiny', status=optimal, cost=17") and len(r) < 120


@pytest.mark.parametrize("mode", ["auto", "cuts", "flow"])
def test_every_connectivity_mode_is_exact(mode):
    """The three MILP loops (interrupt at subtours, finish then cut, flow rows) all reach the
    brute-force optimum on 8 random 4-6 node instances, closed and open."""
    rng = np.random.default_rng(3)
    for i in range(8):
        t = _random_tpp(rng, int(rng.integers(4, 7)), 3, bool(i % 2))
        for open_path in (False, True):
            res = solve(t, open_path=open_path, connectivity=mode, tree="highs")
            assert res.status == SolveStatus.OPTIMAL
            assert res.cost == pytest.approx(_brute_force(t, open_path))


def test_auto_switch_to_flow_rows_is_exact():
    """``"auto"`` with ``flow_after=0`` (flow rows after the first subtour restart) reaches
    the brute-force optimum on random 5-7 node instances and the ``"cuts"`` optimum on 22
    random 10-24 node ones (capacitated or not, closed or open); the switch really happens
    on some of them (the second set runs "auto" after a weak root of 1-2 cut rounds)."""
    from sh_opt.tpp._milp import solve_arrays

    def raw(t, open_path, mode, flow_after=2, rounds=300):
        r = solve_arrays(t.dist, t.depot, t.price, t.quantity, t.demand, open_path=open_path,
                         integral=True, connectivity=mode, flow_after=flow_after, tree="highs",
                         max_root_rounds=rounds)
        assert r.status == "OPTIMAL"
        return r

    rng = np.random.default_rng(7)
    switched = 0
    for i in range(6):
        t = _random_tpp(rng, int(rng.integers(5, 8)), 3, bool(i % 2))
        for open_path in (False, True):
            r = raw(t, open_path, "auto", flow_after=0)
            switched += r.flow_added
            assert r.routing_cost + r.purchase_cost == pytest.approx(_brute_force(t, open_path))
    rng = np.random.default_rng(17)
    for i in range(22):
        t = _random_tpp(rng, int(rng.integers(10, 25)), int(rng.integers(2, 6)), bool(i % 2))
        open_path = i % 3 == 0
        r = raw(t, open_path, "auto", flow_after=0, rounds=1 + i % 2)  # a weak root
        switched += r.flow_added
        ref = raw(t, open_path, "cuts")
        assert r.routing_cost + r.purchase_cost == pytest.approx(
            ref.routing_cost + ref.purchase_cost)
    assert switched >= 2
