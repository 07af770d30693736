"""mcts (sh_opt.policies.mcts): the optimum with a large budget on tiny instances, determinism
as a function of the belief key, the time budget, tree reuse in a stepping session."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import box4, corridor, line3, make_lab, paper_rule, two_objects4

import sh_opt
from sh_opt.belief import Belief, outcome_distribution
from sh_opt.errors import PolicyError
from sh_opt.policies import get
from sh_opt.policies.mcts import MCTS


def _after_start(inst):
    return Belief.prior(inst).observe_mask(inst.start, 0)


@pytest.mark.parametrize("make", [line3, box4, two_objects4, corridor,
                                  lambda: paper_rule(6, n_objects=3, seed=1),
                                  lambda: paper_rule(7, n_objects=2, seed=4)])
def test_a_large_budget_reaches_the_optimum_on_tiny_instances(make):
    inst = make()
    opt = sh_opt.evaluate(inst, "optimal").expected_cost
    pol = get("mcts", n_simulations=400, estimator="exact", exploration=1.0)
    assert sh_opt.evaluate(inst, pol).expected_cost == pytest.approx(opt, rel=1e-9)


def test_the_default_mcts_on_box4_by_hand():
    """box4's optimum is 4.2 (a, then b, then c); the default search finds it."""
    assert sh_opt.evaluate(box4(), "mcts").expected_cost == pytest.approx(4.2)


def test_a_tiny_budget_still_finishes_every_hunt():
    inst = make_lab()
    ev = sh_opt.evaluate(inst, get("mcts", n_simulations=1))
    assert ev.expected_cost >= sh_opt.evaluate(inst, "optimal").expected_cost - 1e-9


def test_simulation_budget_decisions_are_a_function_of_the_key():
    inst = paper_rule(9, seed=3)
    b = _after_start(inst)
    a = get("mcts", n_simulations=60, seed=7)
    a.prepare(inst)
    first = a.choose(b)
    other = get("mcts", n_simulations=60, seed=7)
    other.prepare(inst)
    a0 = int(b.candidates[-1])
    _, m = max(outcome_distribution(b, a0))
    other.choose(b.observe_mask(a0, m))  # another search first: must not change the root's
    assert other.choose(b) == first
    assert other.deterministic and not get("mcts", reuse=True).deterministic
    root1 = get("mcts", n_simulations=60, seed=7)
    root1.prepare(inst)
    root2 = get("mcts", n_simulations=60, seed=7)
    root2.prepare(inst)
    q1 = sorted((x.a, x.q, x.n) for x in root1.search(b).actions)
    q2 = sorted((x.a, x.q, x.n) for x in root2.search(b).actions)
    assert q1 == q2


def test_time_budget_is_not_deterministic_and_is_scored_by_monte_carlo():
    inst = paper_rule(8, seed=0)
    pol = get("mcts", time_budget_s=0.002)
    assert not pol.deterministic
    with pytest.raises(PolicyError, match="not deterministic"):
        sh_opt.evaluate(inst, pol)
    ev = sh_opt.evaluate(inst, get("mcts", time_budget_s=0.002), method="auto", n_hunts=20)
    assert ev.method == "monte-carlo" and ev.n_hunts == 20
    pol.prepare(inst, np.random.default_rng(0))
    pol.choose(_after_start(inst))
    assert pol.info()["simulations"] >= 1


def test_the_session_keeps_the_subtree_of_the_reached_belief():
    inst = paper_rule(9, seed=3)
    pol = MCTS(n_simulations=80, reuse=True)
    s = sh_opt.start(inst, pol)
    s.observe(s.next_node(), [])
    target = s.next_node()
    tree_before = dict(pol.tree_)
    node = inst.node_index[target]
    b = s.belief
    # report the most likely outcome at the target
    _, m = max(outcome_distribution(b, node))
    seen = [inst.objects[k].name for k in range(inst.n_objects) if m >> k & 1]
    s.observe(target, seen)
    reached = s.belief.key
    assert reached in tree_before  # the search had built the reached belief's node
    kept = tree_before[reached]
    if not s.done:
        s.next_node()
        assert pol.tree_[reached] is kept  # the same node object, searched further
        assert pol.stats_["reused_nodes"] >= 1
        assert kept.n >= 80
        # every kept node is reachable from the new root (the rest was dropped)
        assert all(k[1] & (1 << reached[0]) for k in pol.tree_)
    pol.prepare(inst)
    assert pol.tree_ == {} and pol.stats_["decisions"] == 0


def test_reuse_never_leaks_across_instances():
    a, b = paper_rule(8, seed=1), paper_rule(8, seed=2)
    pol = MCTS(n_simulations=30, reuse=True)
    pol.prepare(a)
    pol.choose(_after_start(a))
    with pytest.raises(PolicyError, match="prepared for"):
        pol.choose(_after_start(b))
    pol.prepare(b)
    assert pol.tree_ == {}
    assert pol.choose(_after_start(b)) in _after_start(b).candidates.tolist()


def test_reuse_runs_in_simulate():
    inst = paper_rule(8, seed=5)
    df = sh_opt.simulate(inst, [MCTS(n_simulations=30, reuse=True), "salesman"], n_hunts=10,
                         seed=1)
    assert len(df) == 20 and (df.cost > 0).any()


def test_mcts_settings_are_checked():
    for bad in [dict(n_simulations=0), dict(time_budget_s=0), dict(estimator="x"),
                dict(exploration=-1), dict(widening=0), dict(widening_exponent=2),
                dict(seed=-1)]:
        with pytest.raises(ValueError):
            get("mcts", **bad)
    with pytest.raises(PolicyError, match="not prepared"):
        get("mcts").choose(_after_start(box4()))


def test_mcts_runs_in_batches_up_to_200_support_nodes():
    """``max_support=None`` is MAX_SUPPORT (200, the 155-support TPP-250 hunt included);
    beyond, too_slow names the size; an explicit setting wins."""
    from sh_opt.policies.mcts import MAX_SUPPORT
    from sh_opt.policies.rollout import EXPENSIVE_SUPPORT, too_slow

    assert MAX_SUPPORT == 200 > EXPENSIVE_SUPPORT
    for k, slow in [(155, False), (201, True)]:
        inst = sh_opt.generate(k + 1, n_objects=k, max_locations=1, exclude_start=True,
                               disjoint=True, seed=0)
        msg = too_slow(get("mcts"), inst)
        assert (msg is not None and f"{k} support nodes" in msg) if slow else msg is None
        assert too_slow(get("rollout"), inst) is not None
    assert too_slow(get("mcts", max_support=100), inst) is not None
    assert get("mcts").get_params()["max_support"] == 200
