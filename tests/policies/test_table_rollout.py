"""table-rollout (sh_opt.policies._rollout_tables): hand-checked values, the cost-improvement
property against every base evaluated exactly, determinism, and a measured near-optimality
check on a 4 x 3 hunt."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box4, corridor, paper_rule, random_instance, two_objects4
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt.belief import Belief, outcome_distribution
from sh_opt.errors import PolicyError
from sh_opt.policies import get
from sh_opt.policies._rollout_core import BASE_NAMES
from sh_opt.policies._rollout_tables import TableBase

SMALL = 1 << 16  # table budget of the tests: k = n_objects - 2 on these instances


def _after_start(inst):
    return Belief.prior(inst).observe_mask(inst.start, 0)


def test_values_on_box4_by_hand():
    """box4 (box at a .15, b .35, c .5; s-a 1, s-b 2, s-c 4, a-b 2, a-c 4, b-c 3), one base,
    ``proximity`` (no tables: one object), one step:

    - a first: 1 + .85 (2 + (.5/.85) 3) = 4.2 (from a the nearest is b, then c);
    - b first: 2 + .65 (2 + (.5/.65) 4) = 5.3 (from b: a at 2 beats c at 3);
    - c first: 4 + .5 (3 + .3 * 2) = 5.8 (from c: b at 3 beats a at 4).
    """
    inst = box4()
    pol = get("table-rollout", bases=["proximity"], top=0, top3=0)
    pol.prepare(inst)
    cand, q = pol.q_values(_after_start(inst))
    assert cand.tolist() == [1, 2, 3]
    np.testing.assert_allclose(q, [4.2, 5.3, 5.8], rtol=1e-12)
    assert pol.choose(_after_start(inst)) == 1
    assert sh_opt.evaluate(inst, pol).expected_cost == pytest.approx(4.2)


def test_the_base_value_is_its_exact_evaluation():
    """The compiled J of each table-completed base equals sh_opt.evaluate of that base."""
    for seed in range(3):
        inst = sh_opt.generate(9, n_objects=4, seed=seed, max_locations=3)
        for rule in BASE_NAMES:
            base = TableBase(rule, table_entries=SMALL)
            cost = sh_opt.evaluate(inst, base).expected_cost
            base.prepare(inst)
            assert base.info()["table_k"] == 2
            b = Belief.prior(inst)
            j = sum(p * (0.0 if nb.done else base.value(nb))
                    for p, m in outcome_distribution(b, inst.start)
                    for nb in [b.observe_mask(inst.start, m)])
            assert j == pytest.approx(cost, rel=1e-12)


@settings(max_examples=30, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_nodes=st.integers(3, 8), n_objects=st.integers(1, 4), seed=st.integers(0, 10**6),
       bases=st.lists(st.sampled_from(BASE_NAMES), min_size=1, max_size=3, unique=True),
       top=st.integers(0, 3), top3=st.integers(0, 2), prune=st.integers(0, 3),
       walls=st.booleans())
def test_never_worse_than_any_of_its_bases(n_nodes, n_objects, seed, bases, top, top3, prune,
                                           walls):
    """The cost-improvement property (formulations/anytime.md, section 6), evaluated exactly,
    for every setting of the lookahead (one, two, three steps; pruned or not)."""
    inst = random_instance(n_nodes, n_objects, seed, walls)
    pol = get("table-rollout", bases=bases, top=top, top3=top3, prune=prune,
              table_entries=SMALL)
    cost = sh_opt.evaluate(inst, pol).expected_cost
    for rule in bases:
        base = sh_opt.evaluate(inst, TableBase(rule, table_entries=SMALL)).expected_cost
        assert cost <= base * (1 + 1e-9) + 1e-9
    assert cost >= sh_opt.evaluate(inst, "optimal").expected_cost * (1 - 1e-9) - 1e-9


def test_the_lookahead_value_bounds_the_policy_and_is_bounded_by_the_bases():
    """J_mu(b) <= min_a Q(b, a) <= J_pi(b) for every base pi, at the first decision."""
    for seed in range(4):
        inst = paper_rule(8, n_objects=4, seed=seed)
        pol = get("table-rollout", table_entries=SMALL)
        pol.prepare(inst)
        b = _after_start(inst)
        if b.done:
            continue
        _, q = pol.q_values(b)

        own = sum(p * (0.0 if nb.done else _exact_from(inst, pol, nb))
                  for p, m in outcome_distribution(b, pol.choose(b))
                  for nb in [b.observe_mask(pol.choose(b), m)])
        own += inst.cost[b.node, pol.choose(b)]
        assert own <= q.min() * (1 + 1e-9)
        for rule in pol.bases:
            base = TableBase(rule, table_entries=SMALL)
            base.prepare(inst)
            assert q.min() <= base.value(b) * (1 + 1e-9)


def _exact_from(inst, pol, belief):
    """Exact expected cost of the (deterministic) policy from ``belief``, by recursion."""
    if belief.done:
        return 0.0
    a = pol.choose(belief)
    return float(inst.cost[belief.node, a]) + sum(
        p * _exact_from(inst, pol, belief.observe_mask(a, m))
        for p, m in outcome_distribution(belief, a))


def test_decisions_are_a_function_of_the_belief_key():
    """A policy that decided other beliefs first (so its memo holds more) decides the same;
    two evaluations agree exactly."""
    inst = sh_opt.generate(13, n_objects=4, min_locations=3, max_locations=3, seed=2,
                           exclude_start=True, disjoint=True)
    b = _after_start(inst)
    fresh = get("table-rollout")
    fresh.prepare(inst)
    used = get("table-rollout")
    used.prepare(inst)
    for a in b.candidates[:4].tolist():
        for _, m in outcome_distribution(b, a):
            nxt = b.observe_mask(a, m)
            if not nxt.done:
                used.choose(nxt)
    c1, q1 = fresh.q_values(b)
    c2, q2 = used.q_values(b)
    np.testing.assert_array_equal(c1, c2)
    np.testing.assert_array_equal(q1, q2)
    assert fresh.choose(b) == used.choose(b)
    e1 = sh_opt.evaluate(inst, get("table-rollout")).expected_cost
    e2 = sh_opt.evaluate(inst, get("table-rollout")).expected_cost
    assert e1 == e2


def test_within_one_percent_of_the_optimum_on_a_4x3_hunt():
    """Measured, not proved: kx3-4x3-s4 of the benchmark, where a one-step rollout of the
    cheap rules is 3.4% and one with the table rule 10% above the optimum."""
    inst = sh_opt.generate(13, n_objects=4, min_locations=3, max_locations=3, seed=4,
                           exclude_start=True, disjoint=True)
    opt = sh_opt.solve(inst).expected_cost
    assert sh_opt.evaluate(inst, get("table-rollout")).expected_cost <= 1.01 * opt
    one_step = get("table-rollout", top=0, top3=0)
    assert sh_opt.evaluate(inst, one_step).expected_cost > 1.01 * opt


@pytest.mark.parametrize("make", [box4, corridor, two_objects4])
def test_runs_under_both_movements(make):
    inst = make()
    for movement in ("direct", "walk"):
        ev = sh_opt.evaluate(inst, get("table-rollout"), movement)
        assert ev.expected_cost >= sh_opt.evaluate(inst, "optimal", movement).expected_cost - 1e-9


def test_prepare_keeps_the_tables_of_an_equal_instance_and_starts_a_fresh_memo():
    inst = sh_opt.generate(13, n_objects=4, min_locations=3, max_locations=3, seed=0,
                           exclude_start=True, disjoint=True)
    pol = get("table-rollout")
    pol.prepare(inst)
    data = pol.data_
    pol.choose(_after_start(inst))
    assert pol.info()["memo_entries"] > 0
    again = sh_opt.generate(13, n_objects=4, min_locations=3, max_locations=3, seed=0,
                            exclude_start=True, disjoint=True)  # equal, another object
    assert again is not inst and again == inst
    pol.prepare(again)
    assert pol.data_ is data and pol.info()["prepare_s"] == 0.0
    assert pol.info()["memo_entries"] == 0
    other = sh_opt.generate(13, n_objects=4, min_locations=3, max_locations=3, seed=1,
                            exclude_start=True, disjoint=True)
    pol.prepare(other)
    assert pol.data_ is not data


def test_refuses_a_belief_of_another_instance_and_an_unprepared_call():
    pol = get("table-rollout")
    with pytest.raises(PolicyError, match="not prepared"):
        pol.choose(_after_start(box4()))
    pol.prepare(box4())
    with pytest.raises(PolicyError, match="prepared for"):
        pol.choose(_after_start(two_objects4()))


@pytest.mark.parametrize(("settings_", "field"), [
    ({"bases": []}, "bases"), ({"bases": ["guess"]}, "bases"),
    ({"bases": ["proximity", "proximity"]}, "bases"), ({"top": -1}, "top"),
    ({"top3": 1.5}, "top3"), ({"prune": -2}, "prune"), ({"table_entries": -1}, "table_entries"),
    ({"table_k": 1}, "table_k"), ({"hard": 0}, "hard"), ({"top": True}, "top"),
])
def test_settings_are_checked(settings_, field):
    with pytest.raises(ValueError, match=f"{field}="):
        get("table-rollout", **settings_)


def test_info_says_how_it_decided():
    inst = sh_opt.generate(13, n_objects=4, min_locations=3, max_locations=3, seed=0,
                           exclude_start=True, disjoint=True)
    pol = get("table-rollout")
    assert pol.info() == {}
    pol.prepare(inst)
    info = pol.info()
    assert info["table_k"] == 2 and info["table_entries"] > 0
    assert "3-step" in info["method"] and "table-greedy" in info["method"]


def test_a_batch_may_skip_it_beyond_the_measured_size():
    from sh_opt.policies.rollout import too_slow

    big = sh_opt.generate(31, n_objects=10, min_locations=3, max_locations=3, seed=0,
                          exclude_start=True, disjoint=True)
    assert "30 support nodes exceed 24" in too_slow(get("table-rollout"), big)
    assert too_slow(get("table-rollout"), box4()) is None
