"""The compiled belief core of table-rollout (sh_opt.policies._rollout_kernels) against
sh_opt/belief.py, where Bayes' rule lives, and its table lookup against sh_opt.exact.tablebase.
"""

from __future__ import annotations

import numpy as np
import pytest
from conftest import paper_rule
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from numba import njit

import sh_opt
from sh_opt.belief import Belief, outcome_distribution
from sh_opt.errors import PolicyError
from sh_opt.exact.tablebase import table_bound
from sh_opt.policies import _rollout_kernels as kern
from sh_opt.policies._rollout_core import build_arrays, local_state


@njit(cache=False)
def _core(cur, visited, found, a, d):  # pragma: no cover
    n_pl, k = len(d.pl_obj), d.n_obj
    post = np.empty(n_pl)
    nlive = np.empty(k, dtype=np.int64)
    kern.posterior(visited, found, d, np.empty(k), post, nlive)
    pany = np.empty(d.n_nodes)
    kern.p_any(post, d, pany)
    out_p = np.empty((1, d.max_out))
    out_m = np.empty((1, d.max_out), dtype=np.int64)
    n = kern.outcomes(a, post, nlive, d, np.empty(k), np.empty(k, dtype=np.int64), out_p,
                      out_m, 0)
    return post, pany, out_p[0, :n].copy(), out_m[0, :n].copy()


@njit(cache=False)
def _tables(cur, visited, found, d):  # pragma: no cover
    return kern.bound(cur, visited, found, d), kern.exact_table(cur, visited, found, d)


def _walk(inst, seed, steps):
    """A belief reached by ``steps`` random moves to candidates with random outcomes."""
    rng = np.random.default_rng(seed)
    b = Belief.prior(inst)
    outs = outcome_distribution(b, inst.start)
    b = b.observe_mask(inst.start, outs[int(rng.integers(len(outs)))][1])
    for _ in range(steps):
        if b.done:
            break
        a = int(rng.choice(b.candidates))
        outs = outcome_distribution(b, a)
        b = b.observe_mask(a, outs[int(rng.integers(len(outs)))][1])
    return b


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_nodes=st.integers(3, 9), n_objects=st.integers(1, 4), seed=st.integers(0, 10**6),
       steps=st.integers(0, 4))
def test_compiled_posterior_p_any_and_outcomes_equal_belief_py(n_nodes, n_objects, seed,
                                                                 steps):
    """Posterior, p_any and the outcome distribution of every candidate, on random beliefs
    of random instances (placements may overlap, the start may hold an object)."""
    inst = sh_opt.generate(n_nodes, n_objects=n_objects, seed=seed, max_locations=3)
    d, nodes = build_arrays(inst, 0)
    local = {int(g): i for i, g in enumerate(nodes)}
    b = _walk(inst, seed, steps)
    if b.done:
        return
    visited, cur = local_state(b, local)
    for a in b.candidates.tolist():
        post, pany, out_p, out_m = _core(max(cur, 0), np.int64(visited), np.int64(b.found),
                                         local[a], d)
        np.testing.assert_allclose(post, b.placement_posterior, atol=1e-12)
        np.testing.assert_allclose(pany, b.p_any[nodes], atol=1e-12)
        want = {}
        for p, m in outcome_distribution(b, a):
            want[m] = want.get(m, 0.0) + p
        got = {}
        for p, m in zip(out_p.tolist(), out_m.tolist(), strict=True):
            got[m] = got.get(m, 0.0) + p
        assert set(got) == set(want)
        for m, p in want.items():
            assert got[m] == pytest.approx(p, abs=1e-12)


def _with_dense_layout_fields(d):
    """``d`` with the fields ``tablebase.table_bound`` reads besides those of ``HuntArrays``:
    each subset's members (from its mask) and the compact layout switched off."""
    from collections import namedtuple

    from sh_opt.exact.tablebase import SubsetTables

    members = np.array([[o for o in range(d.n_obj) if m >> o & 1] for m in d.sub_masks],
                       dtype=np.int64)
    extra = {k: v for k, v in SubsetTables.empty(d.n_obj).fields().items()
             if k not in d._fields}
    extra.update(sub_members=members, sub_compact=0)
    full = namedtuple("TableView", d._fields + tuple(extra))
    return full(*d, *extra.values())


def test_compiled_table_lookup_equals_tablebase():
    """``bound``/``exact_table`` read the sub-hunt tables as ``tablebase.table_bound`` does."""
    for seed in range(3):
        inst = sh_opt.generate(16, n_objects=5, min_locations=2, max_locations=3, seed=seed,
                               exclude_start=True, disjoint=True)
        d, nodes = build_arrays(inst, 1 << 20)
        assert d.sub_k == 3  # n_objects - 2
        full = _with_dense_layout_fields(d)
        local = {int(g): i for i, g in enumerate(nodes)}
        for s in range(20):
            b = _walk(inst, 100 * seed + s, s % 6)
            if b.done:
                continue
            visited, cur = local_state(b, local)
            lb, exact = _tables(cur, np.int64(visited), np.int64(b.found), d)
            v, is_exact = table_bound(cur, np.int64(visited), np.int64(b.found), full)
            assert lb == v
            assert (exact >= 0) == is_exact and (not is_exact or exact == v)


def test_the_tables_hold_the_optimum_of_the_last_objects():
    """Once two objects remain unfound the table value is the Bayes optimum from there."""
    inst = sh_opt.generate(10, n_objects=4, min_locations=2, max_locations=2, seed=3,
                           exclude_start=True, disjoint=True)
    d, nodes = build_arrays(inst, 1 << 20)
    local = {int(g): i for i, g in enumerate(nodes)}
    # find the first two objects where they are, then compare with the exact optimum
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    for k in (0, 1):
        n = inst.objects[k].placements[0].nodes[0]
        b = b.observe_mask(n, 1 << k)
    rest = sh_opt.Instance.from_matrix(
        inst.cost.tolist(),
        {o.name: {inst.nodes[p.nodes[0]]: float(q) for p, q in
                  zip(o.placements, b.posterior(j + 2), strict=True) if q > 0}
         for j, o in enumerate(inst.objects[2:])},
        start=inst.nodes[b.node], nodes=list(inst.nodes))
    visited, cur = local_state(b, local)
    _, exact = _tables(cur, np.int64(visited), np.int64(b.found), d)
    assert exact == pytest.approx(sh_opt.solve(rest).expected_cost, rel=1e-9)


def test_tables_never_cover_the_whole_hunt():
    for k in (2, 3, 4):
        inst = sh_opt.generate(3 * k + 1, n_objects=k, min_locations=3, max_locations=3,
                               seed=0, exclude_start=True, disjoint=True)
        d, _ = build_arrays(inst, 1 << 24)
        assert d.sub_k == (k - 2 if k >= 4 else 0)
        assert d.sub_lookup[d.full] < 0 if d.sub_k else True


def test_a_state_too_large_for_the_memo_key_is_refused():
    inst = sh_opt.generate(61, n_objects=20, max_locations=3, seed=0, exclude_start=True,
                           disjoint=True)
    with pytest.raises(PolicyError, match="too large for 'table-rollout'.*bits"):
        build_arrays(inst, 0)


def test_local_state_maps_visited_nodes_and_the_robot():
    inst = paper_rule(6, seed=1)
    d, nodes = build_arrays(inst, 0)
    local = {int(g): i for i, g in enumerate(nodes)}
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    a = int(b.candidates[-1])
    b = b.observe_mask(a, 0) if not b.done else b
    visited, cur = local_state(b, local)
    assert cur == local[a]
    assert visited >> local[a] & 1
    assert bin(visited).count("1") == sum(1 for g in local if b.visited >> g & 1)


@njit(cache=False)
def _twin_steps(cur, visited, found, rule, d, sc):  # pragma: no cover
    """Each per-state step of ``_cheap_value`` on arrays and on ``d``, side by side."""
    n_pl, k, n = len(d.pl_obj), d.n_obj, d.n_nodes
    post, post_a = np.empty(n_pl), np.empty(n_pl)
    nlive, nlive_a = np.empty(k, dtype=np.int64), np.empty(k, dtype=np.int64)
    kern.posterior(visited, found, d, np.empty(k), post, nlive)
    kern._posterior_a(visited, found, d.pl_obj, d.pl_prob, d.pl_mask, np.empty(k), post_a,
                      nlive_a)
    pany, pany_a, nexp, nexp_a = np.empty(n), np.empty(n), np.zeros(n), np.zeros(n)
    move = kern._cheap_rule(rule, d.cost[cur], post, d, pany, nexp)
    move_a = kern._cheap_move_a(rule, cur, d.cost, post, n, d.node_ptr, d.node_pl, d.pl_obj,
                                pany_a, nexp_a)
    n_out = n_out_a = 0
    out_p, out_m = np.zeros((1, d.max_out)), np.zeros((1, d.max_out), dtype=np.int64)
    out_pa, out_ma = np.zeros((3, d.max_out)), np.zeros((3, d.max_out), dtype=np.int64)
    if move >= 0:
        n_out = kern.outcomes(move, post, nlive, d, np.empty(k), np.empty(k, dtype=np.int64),
                              out_p, out_m, 0)
        n_out_a = kern._outcomes_a(move, post, nlive, k, d.node_ptr, d.node_pl, d.pl_obj,
                                   np.empty(k), np.empty(k, dtype=np.int64), out_pa, out_ma, 2)
    exact = kern.exact_table(cur, visited, found, d)
    exact_a = kern._exact_a(cur, visited, found, d.full, k, n, d.sub_k, d.sub_lookup,
                            d.sub_stride, d.sub_offset, d.sub_values, d.sub_radix,
                            d.sub_obj_nodes, d.sub_obj_ns, d.sub_pat2dig)
    key = kern.canonical_key(cur, visited, found, d)
    key_a = kern._key_a(cur, visited, found, k, n, d.obj_support)
    return ((post, nlive, pany, nexp, move, out_p[0, :n_out], out_m[0, :n_out], exact, key),
            (post_a, nlive_a, pany_a, nexp_a, move_a, out_pa[2, :n_out_a], out_ma[2, :n_out_a],
             exact_a, key_a))


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_nodes=st.integers(4, 10), n_objects=st.integers(2, 5), seed=st.integers(0, 10**6),
       steps=st.integers(0, 4), disjoint=st.booleans())
def test_the_cheap_base_loop_equals_the_general_loop_bit_for_bit(n_nodes, n_objects, seed,
                                                                 steps, disjoint):
    """``_cheap_value`` (arrays read out once, array-level twins of the per-state steps) gives
    the same numbers, bit for bit, as the general base-value loop on ``d`` (the one
    ``table-greedy`` runs), step by step and for the whole value, with and without tables."""
    from sh_opt.policies._rollout_core import new_scratch

    n_nodes = max(n_nodes, 3 * n_objects + 1) if disjoint else n_nodes
    inst = sh_opt.generate(n_nodes, n_objects=n_objects, seed=seed, max_locations=3,
                           min_locations=2 if disjoint else 1, exclude_start=disjoint,
                           disjoint=disjoint)
    for entries in (0, 1 << 16):
        d, nodes = build_arrays(inst, entries)
        sc = new_scratch(d, 4)
        local = {int(g): i for i, g in enumerate(nodes)}
        b = _walk(inst, seed, steps)
        if b.done:
            return
        visited, cur = local_state(b, local)
        cur, visited, found = max(cur, 0), np.int64(visited), np.int64(b.found)
        for rule in (0, 1, 2):
            general, arrays = _twin_steps(cur, visited, found, rule, d, sc)
            for x, y in zip(general, arrays, strict=True):
                np.testing.assert_array_equal(x, y)
            v = kern._cheap_value(rule, cur, visited, found, d, kern.new_memo(), sc, rule)
            w = kern._table_base_value(rule, cur, visited, found, d, kern.new_memo(), sc)
            assert v == w  # exact, not approximate
