"""The flow cover family and the pool purge of ``sh_opt.tpp._formulation.Model``."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from test_tpp_solver import _random_tpp, tiny_tpps

from sh_opt.tpp._formulation import Model, _knapsack_min
from sh_opt.tpp._tour import PurchaseTable

ALL = ("link", "gsec", "conn", "cover", "fcover")


def _separated_rows(t, open_path: bool, seed: int, families: tuple[str, ...], family: str,
                    n_random: int) -> tuple[Model, list]:
    """The model and the ``family`` rows that ``Model.separate`` finds (with ``families``)
    at ``n_random`` random fractional points with random purchases ``z``, then at up to 10
    LP points."""
    m = Model(t.dist, 0, t.price, t.quantity, t.demand, open_path)
    m.record = []
    rng = np.random.default_rng(seed)
    for _ in range(n_random):
        x = rng.random(m.ne) * (rng.random(m.ne) < 0.6)
        y = np.clip(rng.random(m.n) + 0.1, 0, 1)
        y[0] = 1.0
        z = rng.random(len(m.oi)) * m.u[m.oi, m.ok] * y[m.oi]
        m.separate(x, y, integral=False, families=families, z=z)
    for _ in range(10):
        m.h.run()
        x, y, z = m.split(np.asarray(m.h.getSolution().col_value))
        if m.separate(x, y, integral=False, families=families, z=z) == 0:
            break
    return m, [r for fam, r in m.record if fam == family]


def _cut_loop(t, open_path: bool, families: tuple[str, ...] = ("link", "gsec", "conn", "cover"),
              rounds: int = 30) -> Model:
    """The model of ``t`` after a root cut loop (separate at the LP point until nothing is
    violated, at most ``rounds`` times), its last LP solved."""
    m = Model(t.dist, 0, t.price, t.quantity, t.demand, open_path)
    for _ in range(rounds):
        m.h.run()
        x, y, z = m.split(np.asarray(m.h.getSolution().col_value))
        if m.separate(x, y, integral=False, families=families, z=z) == 0:
            break
    m.h.run()
    return m


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tiny_tpps())
def test_every_flow_cover_holds_at_every_feasible_purchase(case):
    """Every ``fcover`` row (separated at random points with random ``z`` and at the root
    LP points) holds for every visited set that can supply the demand and EVERY purchase
    vertex of its product (fill the visited markets in every order: a row is linear in
    ``z``, so the vertices are all that need checking)."""
    t, open_path, seed = case
    m, rows = _separated_rows(t, open_path, seed, ALL, "fcover", n_random=6)
    table = PurchaseTable(t.price, t.quantity, t.demand)
    markets = range(1, t.n_nodes)
    for r in range(t.n_nodes):
        for subset in itertools.combinations(markets, r):
            mask = np.zeros(t.n_nodes, bool)
            mask[[0, *subset]] = True
            if table.plan(mask) is None:
                continue
            for lo, hi, idx, val in rows:
                k = int(m.ok[idx[0] - m.zoff])
                offs = np.flatnonzero(m.ok == k)
                here = [int(i) for i in np.flatnonzero(mask) if m.u[i, k] > 0]
                for order in itertools.permutations(here):
                    col = np.zeros(m.zoff + len(m.oi))
                    col[m.yoff + np.flatnonzero(mask)] = 1.0
                    left = float(t.demand[k])
                    for i in order:
                        take = min(left, float(m.u[i, k]))
                        col[m.zoff + offs[m.oi[offs] == i][0]] = take
                        left -= take
                    act = float(np.dot(col[idx], val))
                    assert lo - 1e-9 <= act <= hi + 1e-9, (lo, act, hi)


def test_flow_covers_are_exercised_and_cut_off_the_point():
    """On random capacitated 9-node TPPs the root LP point violates some flow cover, the
    separated row really cuts it off, and the re-solved LP bound does not decrease."""
    found = 0
    for seed in range(8):
        t = _random_tpp(np.random.default_rng(300 + seed), 9, 4, True)
        m = Model(t.dist, 0, t.price, t.quantity, t.demand, False)
        for _ in range(30):  # the root loop without flow covers
            m.h.run()
            x, y, z = m.split(np.asarray(m.h.getSolution().col_value))
            if m.separate(x, y, integral=False) == 0:
                break
        before = m.h.getInfo().objective_function_value
        col = np.asarray(m.h.getSolution().col_value)
        m.record = []
        m.separate(x, y, integral=False, families=("fcover",), z=z)
        for _, (_lo, hi, idx, val) in m.record:
            assert float(np.dot(col[idx], val)) > hi + 1e-6
            found += 1
        m.h.run()
        assert m.h.getInfo().objective_function_value >= before - 1e-6
    assert found > 0


def test_knapsack_min_is_the_least_cost_set():
    """``_knapsack_min`` against enumeration on random small knapsacks."""
    rng = np.random.default_rng(4)
    for _ in range(200):
        m = int(rng.integers(1, 8))
        cost = rng.random(m)
        w = rng.integers(1, 6, m)
        need = int(rng.integers(0, w.sum() + 2))
        got = _knapsack_min(cost, w, need)
        best = min((sum(cost[list(c)]) for r in range(m + 1)
                    for c in itertools.combinations(range(m), r)
                    if w[list(c)].sum() >= need), default=None)
        if best is None:
            assert got is None
        else:
            assert w[got].sum() >= need
            assert abs(cost[got].sum() - best) < 1e-12


def test_purge_slack_deletes_only_slack_rows_and_frees_their_keys():
    """After the root loop, purging keeps the LP value, deletes only cut rows, removes their
    keys from the pool (so they can be separated again) and keeps the keys of the rest."""
    m = _cut_loop(_random_tpp(np.random.default_rng(8), 12, 4, True), False)
    value = m.h.getInfo().objective_function_value
    rows, keys = m.h.getNumRow(), set(m.cut_keys)
    gone = m.purge_slack()
    assert gone > 0
    assert m.h.getNumRow() == rows - gone
    assert len(m.row_keys) == m.h.getNumRow() - m.n_base_rows
    assert set(m.row_keys) <= m.cut_keys <= keys
    assert len(keys) - len(m.cut_keys) == gone
    m.h.run()
    assert abs(m.h.getInfo().objective_function_value - value) < 1e-6 * max(1.0, value)


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tiny_tpps())
def test_every_purchase_connectivity_cut_holds_at_every_tour_and_purchase(case):
    """Every ``pconn`` row (separated at random fractional points with random ``z`` and at
    the root LP points) holds at EVERY feasible tour (every visited set that can supply the
    demand, every visiting order) with EVERY purchase vertex of the row's product (fill the
    visited markets in every order; the row is linear in ``z`` and has one product's ``z``
    only, so the vertices are all that need checking)."""
    t, open_path, seed = case
    m, rows = _separated_rows(t, open_path, seed, ("link", "gsec", "conn", "cover", "pconn"),
                              "pconn", n_random=8)
    table = PurchaseTable(t.price, t.quantity, t.demand)
    for r in range(t.n_nodes):
        for subset in itertools.combinations(range(1, t.n_nodes), r):
            mask = np.zeros(t.n_nodes, bool)
            mask[[0, *subset]] = True
            plan = table.plan(mask)
            if plan is None:
                continue
            for perm in itertools.permutations(subset):
                base = m.start_vector([0, *perm], plan)
                for lo, hi, idx, val in rows:
                    k = int(m.ok[idx[0] - m.zoff])
                    offs = np.flatnonzero(m.ok == k)
                    here = [int(i) for i in np.flatnonzero(mask) if m.u[i, k] > 0]
                    for order in itertools.permutations(here):
                        col = base.copy()
                        col[m.zoff + offs] = 0.0
                        left = float(t.demand[k])
                        for i in order:
                            take = min(left, float(m.u[i, k]))
                            col[m.zoff + offs[m.oi[offs] == i][0]] = take
                            left -= take
                        act = float(np.dot(col[idx], val))
                        assert lo - 1e-9 <= act <= hi + 1e-9, (lo, act, hi)


@pytest.mark.parametrize("sparse", [False, True])
def test_purchase_connectivity_cuts_fire_and_cut_off_the_point(sparse):
    """A hand-made LP point that satisfies every degree row: two markets 1, 2 that can each
    supply the whole demand (2 units), both half-visited by the half-weight cycle
    0-1-2-0, each selling half the demand (``z = u y = 1``); the root's other unit of
    degree goes to a market 3 that sells nothing (``x_03 = 1``, ``y_3 = 1/2``). No
    ``gsec`` row is violated (``x(delta(T)) = 1 = 2 y_i``), but ``T = {1, 2}`` buys all of
    the demand while entered by one half visit, so the row
    ``(2 / d) z(T) - x(delta(T)) <= 0`` is found, violated by exactly 1, in the
    ``x(delta(T))`` form and in the sparse forms (``Model.cut_terms``) alike."""
    import math as _m

    d = np.array([[0, 10, 10, 5], [10, 0, 1, 9], [10, 1, 0, 9], [5, 9, 9, 0]], float)
    price = np.array([[_m.inf], [1.0], [1.0], [_m.inf]])
    qty = np.array([[0], [2], [2], [0]])
    demand = np.array([2])
    m = Model(d, 0, price, qty, demand, False)
    m.sparse_rows = sparse
    m.record = []
    x = np.zeros(m.ne)
    x[m.eid[0, 1]] = x[m.eid[1, 2]] = x[m.eid[0, 2]] = 0.5
    x[m.eid[0, 3]] = 1.0
    y = np.array([1.0, 0.5, 0.5, 0.5])
    z = np.array([1.0, 1.0])
    col = np.zeros(m.h.getNumCol())
    col[: m.ne] = x
    col[m.yoff : m.yoff + m.n] = y
    col[m.zoff :] = z
    for v in range(m.n):  # the point satisfies every degree row
        assert x[[m.eid[v, w] for w in range(m.n) if w != v]].sum() == 2 * y[v]
    assert m.separate(x, y, integral=False, families=("gsec",), z=z) == 0
    m.separate(x, y, integral=False, families=("pconn",), z=z)
    rows = [r for fam, r in m.record if fam == "pconn"]
    assert len(rows) == 1
    lo, hi, idx, val = rows[0]
    assert float(np.dot(col[idx], val)) - hi == pytest.approx(1.0)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tiny_tpps())
def test_the_sparse_forms_of_x_delta_are_equal_at_every_tour_and_lp_point(case):
    """``Model.cut_terms(T)`` (the sparsest of ``x(delta(T))``, ``2 y(T) - 2 x(E(T))``,
    ``2 y(V - T) - 2 x(E(V - T))``) equals ``x(delta(T))`` at every feasible tour and at
    the root LP points (both satisfy the degree rows), for every ``T`` without the root;
    ``test_cut_terms_chooses_the_sparsest_form`` shows that each form is chosen."""
    from test_tpp_solver import _feasible_points

    t, open_path, seed = case
    m = Model(t.dist, 0, t.price, t.quantity, t.demand, open_path)
    m.sparse_rows = True
    ncol = m.h.getNumCol()
    points = [np.concatenate([p, np.zeros(ncol - len(p))])
              for p in _feasible_points(t, open_path, m)]
    for _ in range(5):
        m.h.run()
        col = np.asarray(m.h.getSolution().col_value)
        points.append(col.copy())
        x, y, z = m.split(col)
        if m.separate(x, y, integral=False, z=z) == 0:
            break
    others = [v for v in range(m.n) if v != m.root]
    for r in range(1, len(others) + 1):
        for sub in itertools.combinations(others, r):
            t_mask = np.zeros(m.n, bool)
            t_mask[list(sub)] = True
            cols, vals = m.cut_terms(t_mask)
            plain = m.delta(t_mask)
            for col in points:
                assert float(np.dot(col[cols], vals)) == pytest.approx(
                    float(col[plain].sum()), abs=1e-7)


def test_cut_terms_chooses_the_sparsest_form():
    """12 nodes: a small ``T`` is written on its inside edges, a ``T`` of all but three
    nodes on the edges of its complement, and with all but two crossing edges fixed at 0
    the plain ``x(delta(T))`` is the sparsest; ``sparse_rows`` off always gives it."""
    t = _random_tpp(np.random.default_rng(4), 12, 2, True)
    m = Model(t.dist, 0, t.price, t.quantity, t.demand, False)
    m.sparse_rows = True

    def form(nodes):
        t_mask = np.zeros(m.n, bool)
        t_mask[nodes] = True
        cols, vals = m.cut_terms(t_mask)
        ys = cols[cols >= m.yoff] - m.yoff
        if len(ys) == 0:
            assert np.array_equal(cols, m.delta(t_mask)) and np.all(vals == 1.0)
            return "delta"
        inner = bool(t_mask[ys].all())
        edges = cols[cols < m.yoff]
        assert np.all(t_mask[m.ei[edges]] == inner) and np.all(t_mask[m.ej[edges]] == inner)
        assert np.all(vals[cols < m.yoff] == -2.0) and np.all(vals[cols >= m.yoff] == 2.0)
        return "inner" if inner else "outer"

    assert form([1, 2]) == "inner"
    assert form(list(range(1, 9))) == "outer"
    half = np.zeros(m.n, bool)
    half[1:7] = True
    cross = m.delta(half)
    m.col_ub[cross[2:]] = 0.0
    assert form(list(range(1, 7))) == "delta"
    m.sparse_rows = False
    m.col_ub[cross] = 1.0
    assert form([1, 2]) == "delta"


def _lp_row(m: Model, i: int) -> tuple[float, float, dict[int, float]]:
    """Row ``i`` of the HiGHS model: its bounds and its nonzero entries."""
    idx = np.array([i], np.int32)
    _, _, lo, hi, nnz = m.h.getRows(1, idx)
    _, _, cols, vals = m.h.getRowsEntries(1, idx)
    entries = zip(cols[:nnz], vals[:nnz], strict=True)
    return float(lo[0]), float(hi[0]), {int(c): float(v) for c, v in entries}


def _same_row(row, lp_row) -> bool:
    lo, hi, cols, vals = row
    want = {int(c): float(v) for c, v in zip(cols, vals, strict=True) if v != 0.0}
    got = lp_row[2]
    return (lo == lp_row[0] and hi == lp_row[1] and want.keys() == got.keys()
            and all(abs(want[c] - got[c]) < 1e-12 for c in want))


@pytest.mark.parametrize("seed", range(8))
def test_row_of_rebuilds_every_pool_row_exactly(seed, monkeypatch):
    """Every cut row in the LP, of every family (pconn included), is what ``row_of`` rebuilds
    from its key: bounds and coefficients, on open paths too, with sparse rows and without."""
    monkeypatch.setenv("SH_OPT_TPP_SPARSE", "1" if seed % 2 else "0")
    rng = np.random.default_rng(100 + seed)
    t = _random_tpp(rng, int(rng.integers(8, 13)), int(rng.integers(3, 6)), seed % 4 < 2)
    m, _ = _separated_rows(t, seed % 3 == 0, seed, (*ALL, "pconn"), "link", 25)
    assert m.sparse_rows == bool(seed % 2)
    assert {"e", "g"} <= {k[0] for k in m.row_keys}
    for i, key in enumerate(m.row_keys):
        assert _same_row(m.row_of(key), _lp_row(m, m.n_base_rows + i)), key
    with pytest.raises(ValueError, match="not a cut pool key"):
        m.row_of(("?", 1))


def test_add_pool_rows_puts_purged_rows_back():
    """Purged rows come back by key, identical, after the current rows; keys already in the
    pool are not added twice; the LP value is the one before the purge."""
    m = _cut_loop(_random_tpp(np.random.default_rng(8), 12, 4, True), False)
    value = m.h.getInfo().objective_function_value
    before = list(m.row_keys)
    rows_before = {k: _lp_row(m, m.n_base_rows + i) for i, k in enumerate(before)}
    assert m.purge_slack() > 0
    gone = [k for k in before if k not in m.cut_keys]
    n_rows = m.h.getNumRow()
    assert m.add_pool_rows(before + gone) == len(gone)
    assert m.h.getNumRow() == n_rows + len(gone)
    assert sorted(map(repr, m.row_keys)) == sorted(map(repr, before))
    assert set(m.row_keys) == m.cut_keys
    for i, key in enumerate(m.row_keys):
        assert _lp_row(m, m.n_base_rows + i) == rows_before[key]
    assert m.add_pool_rows(before) == 0
    m.h.run()
    assert abs(m.h.getInfo().objective_function_value - value) < 1e-6 * max(1.0, value)


def test_a_stored_basis_restores_on_a_pool_that_lacks_its_tight_rows():
    """The basis of an optimal LP with cuts is restored (1) on another model of the same TPP
    that has none of those cuts (another process's pool) and (2) on the same model after a
    branching moved the LP point and a purge there deleted some of its tight rows: the tight
    rows are put back, HiGHS takes the basis, and the LP is optimal at once (no simplex
    iteration) with the same value (the slack cuts left out have zero duals). 12 random TPPs,
    closed and open."""
    from sh_opt.tpp._bnb import _restore_basis, _save_basis

    purged_tight = 0
    for seed in range(12):
        rng = np.random.default_rng(300 + seed)
        t = _random_tpp(rng, int(rng.integers(9, 13)), int(rng.integers(3, 6)), seed % 2 == 0)
        open_path = seed % 3 == 0
        a = _cut_loop(t, open_path, (*ALL, "pconn"))
        value = a.h.getInfo().objective_function_value
        saved = _save_basis(a, a.h)
        assert saved is not None
        tight = {k for k, _ in saved[2]}
        b = Model(t.dist, 0, t.price, t.quantity, t.demand, open_path)
        assert _restore_basis(b, b.h, saved)
        assert set(b.row_keys) == tight
        b.h.run()
        assert b.h.getInfo().simplex_iteration_count == 0
        assert abs(b.h.getInfo().objective_function_value - value) < 1e-6 * max(1.0, value)
        # branch on the most fractional market, purge at the new point, undo the branching
        y = a.split(np.asarray(a.h.getSolution().col_value))[1]
        frac = np.abs(y - np.rint(y))
        if frac.max() > 1e-6:
            col = a.yoff + int(np.argmax(frac))
            a.h.changeColBounds(col, 0.0, 0.0)
            a.h.run()
            a.purge_slack()
            a.h.changeColBounds(col, float(a.col_lb[col]), float(a.col_ub[col]))
        purged_tight += len(tight - a.cut_keys)
        assert _restore_basis(a, a.h, saved)
        assert tight <= a.cut_keys
        a.h.run()
        assert a.h.getInfo().simplex_iteration_count == 0
        assert abs(a.h.getInfo().objective_function_value - value) < 1e-6 * max(1.0, value)
    assert purged_tight > 0
