"""rollout (sh_opt.policies.rollout): hand-checked lookahead values, the cost-improvement
property evaluated exactly on random instances, determinism of the sampled estimator."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box4, corridor, paper_rule, random_instance, two_objects4
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt.belief import Belief, outcome_distribution
from sh_opt.policies import get
from sh_opt.policies._lookahead import CostToGo, key_stream
from sh_opt.policies.rollout import EXPENSIVE_SUPPORT, candidate_set, too_slow


def _after_start(inst):
    return Belief.prior(inst).observe_mask(inst.start, 0)


def test_rollout_values_on_box4_by_hand():
    """box4 (box at a .15, b .35, c .5; s-a 1, s-b 2, s-c 4, a-b 2, a-c 4, b-c 3), base
    salesman-replan, exact cost-to-go:

    - a first: 1 + .85 (2 + (.5/.85) 3) = 4.2 (from a the base goes b, then c);
    - b first: 2 + .65 (2 + (.5/.65) 4) = 5.3 (from b: b-a-c 6 beats b-c-a 7);
    - c first: 4 + .5 (3 + .3 * 2) = 5.8 (from c: c-b-a 5 beats c-a-b 6).
    """
    inst = box4()
    pol = get("rollout", estimator="exact")
    pol.prepare(inst)
    cand, q = pol.q_values(_after_start(inst))
    assert cand.tolist() == [1, 2, 3]
    np.testing.assert_allclose(q, [4.2, 5.3, 5.8], rtol=1e-12)
    assert pol.choose(_after_start(inst)) == 1
    assert sh_opt.evaluate(inst, pol).expected_cost == pytest.approx(4.2)


def test_two_step_lookahead_on_box4_is_the_optimum():
    inst = box4()
    opt = sh_opt.evaluate(inst, "optimal").expected_cost
    pol = get("rollout", estimator="exact", depth=2)
    assert sh_opt.evaluate(inst, pol).expected_cost == pytest.approx(opt)


BASES = ["salesman-replan", "proximity", "prob-prox", "salesman", "probability"]


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(n_nodes=st.integers(3, 7), n_objects=st.integers(1, 3), seed=st.integers(0, 10**6),
       base=st.sampled_from(BASES), depth=st.integers(1, 2), walls=st.booleans())
def test_exact_rollout_is_never_worse_than_its_base(n_nodes, n_objects, seed, base, depth,
                                                    walls):
    """The cost-improvement property (formulations/anytime.md), evaluated exactly."""
    inst = random_instance(n_nodes, n_objects, seed, walls)
    base_cost = sh_opt.evaluate(inst, base).expected_cost
    pol = get("rollout", base=base, estimator="exact", depth=depth,
              prune=2 if depth == 2 else None)
    cost = sh_opt.evaluate(inst, pol).expected_cost
    assert cost <= base_cost * (1 + 1e-9) + 1e-9
    assert cost >= sh_opt.evaluate(inst, "optimal").expected_cost * (1 - 1e-9) - 1e-9


def test_the_rollout_value_bounds_its_own_cost():
    """With exact cost-to-go, min_a Q(b, a) is >= the rollout's own exact cost from b."""
    for seed in range(5):
        inst = paper_rule(7, n_objects=3, seed=seed)
        pol = get("rollout", estimator="exact")
        pol.prepare(inst)
        b = _after_start(inst)
        _, q = pol.q_values(b)
        own = CostToGo(inst, pol, exact_max_arrangements=0)  # the rollout as a "base"
        assert own.exact(b) <= q.min() * (1 + 1e-9)
        base = CostToGo(inst, pol.base_, exact_max_arrangements=0)
        assert q.min() <= base.exact(b) * (1 + 1e-9)


def test_sampled_estimator_is_a_deterministic_function_of_the_key():
    inst = paper_rule(9, seed=2)
    b = _after_start(inst)
    a = get("rollout", estimator="sample", n_samples=8, seed=5)
    a.prepare(inst)
    other = get("rollout", estimator="sample", n_samples=8, seed=5)
    other.prepare(inst)
    # other decides a successor first: the root's decision must not depend on that
    a0 = int(b.candidates[0])
    _, m = max(outcome_distribution(b, a0))
    nxt = b.observe_mask(a0, m)
    if not nxt.done:
        other.choose(nxt)
    np.testing.assert_array_equal(a.q_values(b)[1], other.q_values(b)[1])
    e1 = sh_opt.evaluate(inst, get("rollout", estimator="sample", n_samples=8, seed=5))
    e2 = sh_opt.evaluate(inst, get("rollout", estimator="sample", n_samples=8, seed=5))
    assert e1.expected_cost == e2.expected_cost


def test_sampled_cost_to_go_converges_to_the_exact_one():
    """CRN samples from the posterior: with many samples the mean is the exact cost-to-go."""
    inst = paper_rule(8, n_objects=3, seed=4)
    base = get("salesman-replan")
    base.prepare(inst)
    ctg = CostToGo(inst, base, exact_max_arrangements=0)
    b = _after_start(inst)
    a0 = int(b.candidates[0])
    b = b.observe_mask(a0, max(outcome_distribution(b, a0))[1])
    u = key_stream(0, b.key).random((4000, inst.n_objects))
    exact = ctg.exact(b)
    sampled = ctg.sampled(b, u)
    assert sampled == pytest.approx(exact, rel=0.03)
    assert ctg.sampled(b, u) == sampled  # same uniforms, same value


def test_sampled_arrangements_follow_the_posterior():
    inst = two_objects4()
    base = get("proximity")
    base.prepare(inst)
    ctg = CostToGo(inst, base, 0)
    b = _after_start(inst).observe_mask(3, 0)  # key not at c: key at b
    u = key_stream(1, b.key).random((20_000, inst.n_objects))
    rows = ctg.sample_arrangements(b, u)
    assert all(r.get(2, 0) & 0b10 for r in rows)  # key always at b (node 2)
    cup_at_a = np.mean([bool(r.get(1, 0) & 0b01) for r in rows])
    assert cup_at_a == pytest.approx(0.2, abs=0.01)


def test_candidate_pruning_keeps_the_base_choice_and_the_nearest():
    inst = paper_rule(10, seed=0)
    b = _after_start(inst)
    cand = b.candidates
    far = int(cand[np.argmax(inst.cost[b.node, cand])])
    kept = candidate_set(b, far, 2)
    assert far in kept.tolist()
    assert int(cand[np.argmin(inst.cost[b.node, cand])]) in kept.tolist()
    assert len(kept) <= 4
    assert candidate_set(b, far, None).tolist() == cand.tolist()


@pytest.mark.parametrize("estimator", ["auto", "open-loop", "sample"])
def test_rollout_estimators_run_under_both_movements(estimator):
    inst = corridor()
    for movement in ("direct", "walk"):
        ev = sh_opt.evaluate(inst, get("rollout", estimator=estimator), movement)
        assert ev.expected_cost >= sh_opt.evaluate(inst, "optimal").expected_cost - 1e-9


def test_rollout_settings_are_checked():
    with pytest.raises(ValueError, match="estimator"):
        get("rollout", estimator="guess")
    with pytest.raises(ValueError, match="depth"):
        get("rollout", depth=0)
    with pytest.raises(ValueError, match="prune"):
        get("rollout", prune=0)
    pol = get("rollout", base="mcts", base_params={"time_budget_s": 0.01})
    with pytest.raises(ValueError, match="deterministic"):
        pol.prepare(box4())
    pol = get("rollout", base="offline-optimal")
    with pytest.raises(ValueError, match="clairvoyant"):
        pol.prepare(box4())


def test_open_loop_estimator_needs_a_planning_base():
    pol = get("rollout", base="proximity", estimator="open-loop")
    pol.prepare(box4())
    with pytest.raises(sh_opt.errors.PolicyError, match="plan"):
        pol.choose(_after_start(box4()))


def test_too_slow_names_the_support_size():
    k = EXPENSIVE_SUPPORT + 1
    inst = sh_opt.generate(k + 1, n_objects=k, max_locations=1, exclude_start=True,
                           disjoint=True, seed=0)
    msg = too_slow(get("rollout"), inst)
    assert msg is not None and "support nodes" in msg
    assert too_slow(get("rollout"), box4()) is None
