"""table-rollout's speed-ups (issue 10, rollout3): the branch and bound of the refinements
gives the decisions and least values of a plain (unpruned) lookahead written here in Python
on ``Belief`` objects; the per-state successor bounds equal the tables' ``bound`` per
successor; the work limits keep the improvement property and determinism."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import random_instance
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt.belief import Belief, outcome_distribution
from sh_opt.hunt import found_masks, sample_arrangements
from sh_opt.policies import get, select
from sh_opt.policies._rollout_core import BASE_NAMES, local_state
from sh_opt.policies._rollout_tables import TableBase

SMALL = 1 << 16


def _kx3(k: int, seed: int) -> sh_opt.Instance:
    return sh_opt.generate(3 * k + 1, n_objects=k, min_locations=3, max_locations=3,
                           seed=seed, exclude_start=True, disjoint=True)


class _Plain:
    """The lookahead of ``formulations/anytime.md`` section 7 without any pruning: ``Q1`` for
    every candidate, ``Q2`` for the ``top`` best, ``Q3`` for the ``top3`` best, on ``Belief``
    objects (outcomes from ``belief.py``); only ``J`` of the bases and the tabled optimum come
    from the kernels."""

    def __init__(self, pol):
        from sh_opt.policies import _rollout_kernels as kern

        self.pol, self.kern = pol, kern
        self.memo = kern.new_memo()

    def _loc(self, b):
        visited, cur = local_state(b, self.pol.local_)
        return max(cur, 0), np.int64(visited), np.int64(b.found)

    def _tabled(self, b):
        cur, v, f = self._loc(b)
        return self.kern.exact_table(cur, v, f, self.pol.data_)

    def v0(self, b):
        if b.done:
            return 0.0
        t = self._tabled(b)
        if t >= 0.0:
            return t
        cur, v, f = self._loc(b)
        return min(self.kern.base_value(int(r), cur, v, f, self.pol.data_, self.memo,
                                        self.pol.scratch_) for r in self.pol.base_ids_)

    def _step(self, b, a, value):
        return float(b.instance.cost[b.node, a]) + sum(
            p * value(b.observe_mask(a, m)) for p, m in outcome_distribution(b, a))

    def q(self, b, top, top3, far3=0.0, extra3=0, close3=0.0):
        cands = [int(a) for a in b.candidates]
        q = {a: self._step(b, a, self.v0) for a in cands}
        for a in sorted(cands, key=lambda a: q[a])[:max(top, top3)]:
            q[a] = min(q[a], self._step(b, a, lambda nb: self._v(nb, 1)))
        ranked = sorted(cands, key=lambda a: q[a])[:top3]
        if far3 > 0 and ranked:  # the best always, the others only within far3 of it
            ranked = [a for a in ranked if a == ranked[0] or q[a] <= q[ranked[0]] * (1 + far3)]
        for a in ranked:
            q[a] = min(q[a], self._step(b, a, lambda nb: self._v(nb, 2)))
        done = set(ranked)
        for _ in range(extra3 if top3 else 0):  # close calls: the least-valued unrefined one
            rest = [a for a in cands if a not in done]
            if not rest:
                break
            a = min(rest, key=lambda a: q[a])
            if q[a] > min(q.values()) * (1 + close3):
                break
            done.add(a)
            q[a] = min(q[a], self._step(b, a, lambda nb: self._v(nb, 2)))
        return cands, q

    def _v(self, b, depth):
        if b.done:
            return 0.0
        t = self._tabled(b)
        if t >= 0.0:
            return t
        top = self.pol.top if depth == 2 else 0
        _, q = self.q(b, top, 0)
        return min(q.values())


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_nodes=st.integers(4, 8), n_objects=st.integers(2, 4), seed=st.integers(0, 10**6),
       top=st.integers(0, 3), top3=st.integers(0, 2),
       far3=st.sampled_from([0.0, 0.001, 0.02, 0.05]), extra3=st.integers(0, 3),
       close3=st.sampled_from([0.0, 0.005, 0.025, 0.2]), walls=st.booleans())
def test_branch_and_bound_decides_as_the_plain_lookahead(n_nodes, n_objects, seed, top, top3,
                                                         far3, extra3, close3, walls):
    """The pruned kernels choose what the unpruned lookahead chooses, with the same least
    value, at every belief of a hunt, close-call rules (``far3``, ``extra3``, ``close3``)
    included (work limits off: the plain lookahead has none)."""
    inst = random_instance(n_nodes, n_objects, seed, walls)
    pol = get("table-rollout", top=top, top3=top3, table_entries=SMALL, work_q1=0, work_q3=0,
              far3=far3, extra3=extra3, close3=close3)
    pol.prepare(inst)
    plain = _Plain(pol)
    fm = found_masks(inst, [int(x) for x in sample_arrangements(inst, 1, seed)[0]])
    b = Belief.prior(inst).observe_mask(inst.start, fm.get(inst.start, 0))
    while not b.done:
        cands, q = plain.q(b, top, top3, far3, extra3, close3)
        arr = np.array(cands)
        vals = np.array([q[a] for a in cands])
        assert pol.choose(b) == select(arr, vals, inst.cost[b.node, arr])
        assert pol.q_values(b)[1].min() == pytest.approx(vals.min(), rel=1e-9)
        a = pol.choose(b)
        b = b.observe_mask(a, fm.get(a, 0))


def test_successor_bounds_equal_the_tables_bound_per_successor():
    """successor_bounds (one address pass per state, deltas per look) gives bound() of every
    successor, bit for bit, at the beliefs of three hunts of a 6 x 3 instance."""
    inst = _kx3(6, 1)
    pol = get("table-rollout")
    pol.prepare(inst)
    d, sc = pol.data_, pol.scratch_
    checked = 0
    for arr in sample_arrangements(inst, 3, 1):
        fm = found_masks(inst, [int(x) for x in arr])
        checked += _check_hunt(pol, d, sc, fm, Belief.prior(inst).observe_mask(inst.start, 0))
    assert checked > 100


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_nodes=st.integers(5, 9), n_objects=st.integers(4, 5), seed=st.integers(0, 10**6),
       hunt=st.integers(0, 3))
def test_successor_bounds_equal_the_tables_bound_with_shared_nodes(n_nodes, n_objects, seed,
                                                                   hunt):
    """The same where placements share nodes (a look changes the digits of several objects,
    found and not found in one outcome): the pending outcomes' maxima, read mask run by mask
    run with only the unfound changed objects' address changes, are bound() of each
    successor."""
    inst = sh_opt.generate(n_nodes, n_objects=n_objects, seed=seed, max_locations=3)
    pol = get("table-rollout", table_entries=1 << 16)
    pol.prepare(inst)
    d, sc = pol.data_, pol.scratch_
    assert d.sub_k >= 2
    fm = found_masks(inst, [int(x) for x in sample_arrangements(inst, hunt + 1, seed)[hunt]])
    b = Belief.prior(inst)
    _check_hunt(pol, d, sc, fm, b.observe_mask(inst.start, fm.get(inst.start, 0)))


def _check_hunt(pol, d, sc, fm, b) -> int:
    from sh_opt.policies import _rollout_kernels as kern

    checked = 0
    while not b.done:
        visited, _ = local_state(b, pol.local_)
        vis, found = np.int64(visited), np.int64(b.found)
        post, nlive = np.empty(len(d.pl_obj)), np.empty(d.n_obj, dtype=np.int64)
        kern.posterior(vis, found, d, np.empty(d.n_obj), post, nlive)
        pany = np.empty(d.n_nodes)
        kern.p_any(post, d, pany)
        kern.state_codes(vis, found, d, sc)
        kern.successor_bounds(vis, found, post, nlive, pany, d, sc, 0)
        for a in range(d.n_nodes):
            for i in range(sc.g_n[a]):
                f = b.found | int(sc.g_m[a, i])
                want = -1.0 if f == d.full else kern.bound(a, np.int64(visited | 1 << a),
                                                           np.int64(f), d)
                assert sc.g_lb[a, i] == want
                checked += 1
        a = pol.choose(b)
        b = b.observe_mask(a, fm.get(a, 0))
    return checked


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_nodes=st.integers(4, 8), n_objects=st.integers(2, 4), seed=st.integers(0, 10**6),
       bases=st.lists(st.sampled_from(BASE_NAMES), min_size=1, max_size=3, unique=True),
       w1=st.integers(0, 14), w3=st.integers(0, 14), wc=st.integers(0, 14),
       walls=st.booleans())
def test_work_limits_keep_the_improvement_property(n_nodes, n_objects, seed, bases, w1, w3, wc,
                                                   walls):
    """With any work limits (small, so that they bite on these hunts) the policy is never
    worse than any of its bases, evaluated exactly."""
    inst = random_instance(n_nodes, n_objects, seed, walls)
    pol = get("table-rollout", bases=bases, table_entries=SMALL, work_q1=w1, work_q3=w3,
              work_cheap=wc)
    cost = sh_opt.evaluate(inst, pol).expected_cost
    for rule in bases:
        base = sh_opt.evaluate(inst, TableBase(rule, table_entries=SMALL)).expected_cost
        assert cost <= base * (1 + 1e-9) + 1e-9


def test_work_limits_bite_and_decisions_stay_a_function_of_the_belief_key():
    """On a 8 x 3 hunt the first decision is heavy (work 24 x 3 = 72 >= 60: one step) and
    cheaper than with the limits off; a policy whose memo holds other beliefs' values decides
    the same, with the same values."""
    inst = _kx3(6, 0)  # 18 open nodes x 2 finds = 36
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    lim = get("table-rollout", work_q1=30, work_q3=30, work_cheap=30)
    off = get("table-rollout", work_q1=0, work_q3=0)
    for p in (lim, off):
        p.prepare(inst)
        p.choose(b)
    assert len(lim.memo_) < len(off.memo_) / 2
    used = get("table-rollout", work_q1=30, work_q3=30, work_cheap=30)
    used.prepare(inst)
    for a in b.candidates[:3].tolist():
        for _, m in outcome_distribution(b, a):
            nxt = b.observe_mask(a, m)
            if not nxt.done:
                used.choose(nxt)
    lim.prepare(inst)
    c1, q1 = lim.q_values(b)
    c2, q2 = used.q_values(b)
    np.testing.assert_array_equal(c1, c2)
    np.testing.assert_array_equal(q1, q2)


def test_bad_work_limits_are_refused():
    with pytest.raises(ValueError, match="work_q1"):
        get("table-rollout", work_q1=-1)
    with pytest.raises(ValueError, match="work_cheap"):
        get("table-rollout", work_cheap=1.5)
