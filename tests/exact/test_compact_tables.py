"""The compact layout of the exact sub-hunt tables (``sh_opt.exact.tablebase.CompactLayout``).

Independent checks: every entry :math:`V_A(c, D)` read from a compact table equals the entry
of the dense table (a separate backward induction, itself tested against brute force in
``test_optimal.py``) on hypothesis instances with pairwise disjoint supports; the closed-form
slot index equals a running count; table bounds never exceed the brute-force optimum and equal
it where the table covers the unfound objects; and the search over compact tables returns the
brute-force optimum.
"""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from test_optimal import _after_start, brute_force_optimum, brute_force_value, policy_value

import sh_opt
from sh_opt import Instance, SolveStatus, solve
from sh_opt.belief import outcome_distribution
from sh_opt.exact._problem import Problem, SearchConfig
from sh_opt.exact.tablebase import _compact_base, _subset_value, compact_size, table_bound

PROPERTY = settings(max_examples=40, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


@st.composite
def disjoint_instances(draw, max_nodes: int = 7, max_objects: int = 3) -> Instance:
    """Random instances whose objects have pairwise disjoint supports: non-metric and
    asymmetric costs, single- and two-node placements (overlapping within an object)."""
    n = draw(st.integers(3, max_nodes))
    upper = draw(st.lists(st.integers(1, 9), min_size=n * n, max_size=n * n))
    m = np.array(upper, dtype=float).reshape(n, n)
    if draw(st.booleans()):
        m = np.triu(m, 1)
        m = m + m.T
    np.fill_diagonal(m, 0.0)
    order = draw(st.permutations(list(range(n))))
    objects, pos = [], 0
    for k in range(draw(st.integers(2, max_objects))):
        size = draw(st.integers(1, 3))
        own = order[pos:pos + size]
        if not own:
            break
        pos += size
        sets = draw(st.lists(st.frozensets(st.sampled_from(own), min_size=1, max_size=2),
                             min_size=1, max_size=3, unique=True))
        weights = draw(st.lists(st.integers(1, 5), min_size=len(sets), max_size=len(sets)))
        objects.append({
            "name": f"o{k}",
            "placements": [{"nodes": [str(i) for i in sorted(s)], "p": w / sum(weights)}
                           for s, w in zip(sets, weights, strict=True)],
        })
    return Instance.from_dict({
        "nodes": [str(i) for i in range(n)], "start": str(draw(st.integers(0, n - 1))),
        "costs": {"type": "matrix", "matrix": m.tolist()}, "objects": objects,
    })


def _tables(inst: Instance, layout: str, k: int | None = None) -> Problem:
    prob = Problem(inst, config=SearchConfig(max_table_k=k, table_layout=layout))
    prob.ensure_tables()
    return prob


def _entries(prob: Problem, s: int) -> np.ndarray:
    """Every V_A(c, D) of subset ``s``, through the search's reader ``_subset_value``."""
    t, pb = prob.tables, prob.pb
    members = t.members[s]
    out = []
    for digs in itertools.product(*[range(int(t.radix[o])) for o in members]):
        digits = np.zeros(pb.n_obj, dtype=np.int64)
        digits[members] = digs
        dig = np.zeros(len(members), dtype=np.int64)
        out.extend(_subset_value(s, c, digits, pb, dig) for c in range(pb.n_nodes))
    return np.array(out)


@PROPERTY
@given(disjoint_instances(), st.sampled_from([None, 2]))
def test_compact_tables_equal_the_dense_tables_entry_by_entry(inst, k):
    dense, compact = _tables(inst, "dense", k), _tables(inst, "compact", k)
    assume(dense.tables.k > 0)  # (one object: no tables)
    assert compact.tables.compact.on == 1 and dense.tables.compact.on == 0
    assert compact.tables.k == dense.tables.k
    assert [int(m) for m in compact.tables.masks] == [int(m) for m in dense.tables.masks]
    for s in range(len(dense.tables.masks)):
        np.testing.assert_allclose(_entries(compact, s), _entries(dense, s), rtol=1e-12)
        radix = [int(dense.tables.radix[o]) for o in dense.tables.members[s]]
        assert np.prod(radix) * dense.pb.n_nodes == len(_entries(dense, s))


@PROPERTY
@given(st.lists(st.integers(1, 5), min_size=1, max_size=4), st.data())
def test_compact_slot_index_is_the_running_count(radix, data):
    """_compact_base(D) = the slots of every smaller code; compact_size = all slots."""
    k = len(radix)
    nunobs = np.array([data.draw(st.lists(st.integers(0, 3), min_size=max(radix),
                                          max_size=max(radix))) for _ in range(k)],
                      dtype=np.int64)
    for r in range(k):
        nunobs[r, radix[r]:] = 0
    cum = np.zeros((k, max(radix) + 1), dtype=np.int64)
    cum[:, 1:] = np.cumsum(nunobs, axis=1)
    ctot = nunobs.sum(axis=1)
    rad = np.array(radix, dtype=np.int64)
    members = np.arange(k, dtype=np.int64)
    stride = np.cumprod([1] + radix[:-1]).astype(np.int64)
    running = 0
    for code in range(int(np.prod(radix))):
        dig = np.array([(code // stride[r]) % radix[r] for r in range(k)], dtype=np.int64)
        assert _compact_base(members, stride, rad, nunobs, cum, ctot, dig) == running
        running += int(sum(nunobs[r, dig[r]] for r in range(k)))
    assert compact_size(radix, ctot.tolist()) == running


@PROPERTY
@given(disjoint_instances(max_nodes=6), st.integers(0, 10_000), st.integers(2, 3))
def test_compact_table_bounds_and_exact_values_against_brute_force(inst, seed, k):
    rng = np.random.default_rng(seed)
    prob = _tables(inst, "compact", k)
    belief = _after_start(inst)[int(rng.integers(len(_after_start(inst))))][1]
    while not belief.done:
        cur, visited, found = prob.state(belief.node, belief.visited, belief.found)
        value, exact = table_bound(cur, visited, found, prob.pb)
        opt = brute_force_value(inst, belief)
        assert value <= opt * (1 + 1e-9) + 1e-12
        unfound = inst.n_objects - bin(found).count("1")
        if prob.tables.k and unfound <= prob.tables.k:
            assert exact
        if exact:
            assert value == pytest.approx(opt, rel=1e-9, abs=1e-12)
        m = int(rng.choice(belief.candidates))
        outs = outcome_distribution(belief, m)
        belief = belief.observe_mask(m, outs[int(rng.integers(len(outs)))][1])


@PROPERTY
@given(disjoint_instances(max_nodes=6), st.sampled_from([2, 3]))
def test_solve_with_compact_tables_equals_brute_force(inst, k):
    res = solve(inst, config=SearchConfig(max_table_k=k, table_layout="compact"))
    assert res.status is SolveStatus.OPTIMAL
    assert res.expected_cost == pytest.approx(brute_force_optimum(inst), rel=1e-9, abs=1e-12)
    ev = sum(p * policy_value(inst, res.policy, b) for p, b in _after_start(inst))
    assert ev == pytest.approx(res.expected_cost, rel=1e-9, abs=1e-12)


def test_auto_layout_is_compact_on_disjoint_supports_and_dense_otherwise():
    disjoint = sh_opt.generate(13, n_objects=4, min_locations=3, max_locations=3, seed=1,
                               exclude_start=True, disjoint=True)
    assert _tables(disjoint, "auto").tables.compact.on == 0  # dense fits k = 4: faster reads
    # 4 objects x 3 single-node placements: 12 slots per object over its 8 digits; under a
    # budget of 30,000 floats dense fits only k = 3 (4 x 13 x 8**3), compact k = 4, but dense
    # leaves 1 object to the search (fewer than COMPACT_MIN_UNTABLED): dense
    small = Problem(disjoint, config=SearchConfig(max_table_entries=30_000))
    small.ensure_tables()
    assert small.tables.compact.on == 0 and small.tables.k == 3
    forced = Problem(disjoint, config=SearchConfig(max_table_entries=30_000,
                                                   table_layout="compact"))
    forced.ensure_tables()
    assert forced.tables.k == 4
    assert len(forced.tables.values) == compact_size([8] * 4, [12] * 4) == 4 * 12 * 8**3
    # 6 objects, 50,000 floats: dense pairs (15 x 19 x 8**2 = 18,240; triples need 194,560)
    # leave 4 objects: compact triples (20 x 3 x 12 x 8**2 = 46,080)
    six = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, seed=0,
                          exclude_start=True, disjoint=True)
    prob = Problem(six, config=SearchConfig(max_table_entries=50_000))
    prob.ensure_tables()
    assert prob.tables.compact.on == 1 and prob.tables.k == 3
    assert len(prob.tables.values) == 20 * compact_size([8] * 3, [12] * 3) == 46_080
    shared = Instance.from_matrix([[0, 1, 2], [1, 0, 1], [2, 1, 0]],
                                  {"a": {"1": 0.5, "2": 0.5}, "b": {"2": 1.0}})
    assert _tables(shared, "auto").tables.compact.on == 0
    with pytest.raises(ValueError, match="pairwise disjoint"):
        _tables(shared, "compact")
    with pytest.raises(ValueError, match="table_layout"):
        SearchConfig(table_layout="sparse")


def test_compact_and_dense_solves_agree_on_a_6x3_hunt():
    inst = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, seed=0,
                           exclude_start=True, disjoint=True)
    a = solve(inst, config=SearchConfig(max_table_k=4, table_layout="compact"))
    b = solve(inst, config=SearchConfig(max_table_k=4, table_layout="dense"))
    assert a.status is b.status is SolveStatus.OPTIMAL
    assert a.expected_cost == pytest.approx(b.expected_cost, rel=1e-12)


def test_a_build_that_would_not_fit_its_time_takes_a_smaller_k(monkeypatch):
    """With the estimate fooled (an enormous assumed rate) and a clock that advances 1 s per
    reading, the first subset "takes" 1 s, so the 20 triples project 19 s over a 10 s budget:
    the pairs (15 subsets, below the calibration threshold of 16) are built instead, and
    they equal the pairs built without a time limit. (The hard stop of the fill is switched
    off here: under this clock every chunk "takes" 1 s; it has its own test below.)"""
    import types

    import sh_opt.exact.tablebase as tb

    inst = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, seed=2,
                           exclude_start=True, disjoint=True)
    ticks = iter(range(10**6))
    monkeypatch.setattr(tb, "time", types.SimpleNamespace(perf_counter=lambda: next(ticks)))
    real_fill = tb._fill_until
    monkeypatch.setattr(tb, "_fill_until", lambda *a: real_fill(*a[:-1], None))
    monkeypatch.setattr(tb, "BUILD_RATE_COMPACT", 1e30)
    monkeypatch.setattr(tb, "CALIBRATE_MIN_SUBSETS", 16)
    quick = Problem(inst, config=SearchConfig(max_table_k=3, table_layout="compact"))
    quick.ensure_tables(max_seconds=10.0)
    pairs = _tables(inst, "compact", 2)
    assert quick.tables.k == 2 and len(quick.tables.masks) == 15
    np.testing.assert_array_equal(quick.tables.values, pairs.tables.values)
    triples = Problem(inst, config=SearchConfig(max_table_k=3, table_layout="compact"))
    triples.ensure_tables(max_seconds=100.0)  # 19 s projected: fits
    assert triples.tables.k == 3


def test_the_table_fill_stops_at_its_time_and_keeps_the_filled_subsets(monkeypatch):
    """A hard stop: with a clock that advances 1 s per reading and 4.5 s to build (no
    calibration: 15 pairs are below its threshold of 16), the fill (chunks of one subset:
    each "takes" 1 s, so the next is sized to half the time left) stops after a few of the
    15 pairs (3 with the present clock readings); they are kept (equal to the full
    build's), the exact lookup names only them, and the solve with them is still optimal
    with the same value."""
    import types

    import sh_opt.exact.tablebase as tb

    inst = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, seed=2,
                           exclude_start=True, disjoint=True)
    full = _tables(inst, "compact", 2)
    ticks = iter(range(10**6))
    monkeypatch.setattr(tb, "time", types.SimpleNamespace(perf_counter=lambda: next(ticks)))
    monkeypatch.setattr(tb, "BUILD_RATE_COMPACT", 1e30)
    monkeypatch.setattr(tb, "CALIBRATE_MIN_SUBSETS", 16)
    part = Problem(inst, config=SearchConfig(max_table_k=2, table_layout="compact"))
    part.ensure_tables(max_seconds=4.5)
    monkeypatch.undo()
    n = len(part.tables.masks)
    assert part.tables.k == 2 and 0 < n < 15
    np.testing.assert_array_equal(part.tables.masks, full.tables.masks[:n])
    np.testing.assert_array_equal(part.tables.values,
                                  full.tables.values[:len(part.tables.values)])
    lookup = part.tables.lookup
    assert set(lookup[lookup >= 0].tolist()) <= set(range(n))
    assert lookup[int(full.tables.masks[-1])] == -1  # an unfilled pair is not "exact"
    from sh_opt.exact.solve import _search

    res = _search(part, (part.local[inst.start], 0, 0, True), None, None, 0.0)
    ref = solve(inst, config=SearchConfig(max_table_entries=0))
    assert res["status"] is SolveStatus.OPTIMAL
    assert res["expected_cost"] == pytest.approx(ref.expected_cost, rel=1e-9)


@PROPERTY
@given(disjoint_instances(max_nodes=8, max_objects=4), st.integers(0, 10_000))
def test_two_pass_compact_max_is_the_max_over_the_unfound_subsets(inst, seed):
    """table_bound's two-pass maximum over the compact tables (_compact_max) equals the
    one-pass maximum of _subset_value over the tabled subsets with no found member, on
    random trajectories (pair tables, so that most states are not exact)."""
    from sh_opt.exact.tablebase import object_digits

    rng = np.random.default_rng(seed)
    prob = _tables(inst, "compact", 2)
    assume(prob.tables.k == 2)
    pb = prob.pb
    start = _after_start(inst)
    belief = start[int(rng.integers(len(start)))][1]
    while not belief.done:
        cur, visited, found = prob.state(belief.node, belief.visited, belief.found)
        value, exact = table_bound(cur, visited, found, pb)
        if not exact:
            digits = np.zeros(pb.n_obj, dtype=np.int64)
            object_digits(visited, found, pb, digits)
            dig = np.zeros(2, dtype=np.int64)
            ref = max([_subset_value(s, cur, digits, pb, dig)
                       for s in range(len(pb.sub_masks)) if not int(pb.sub_masks[s]) & found]
                      + [0.0])
            assert value == ref
        m = int(rng.choice(belief.candidates))
        outs = outcome_distribution(belief, m)
        belief = belief.observe_mask(m, outs[int(rng.integers(len(outs)))][1])
