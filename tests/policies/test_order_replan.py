"""The re-planning closed-loop cost (``_order_replan.replan_cost``) against hunts replayed with
``Belief.observe_mask`` (hypothesis, small random instances with multi-node placements), its
no-re-planning case against ``skip_cost``, and ``mcts(root_replan=K)``
(``_mcts_replan.RootReplan``): the choice among the proposals, determinism, errors."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from conftest import random_beliefs
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt.belief import Belief
from sh_opt.errors import PolicyError
from sh_opt.policies import _order_kernels as okern
from sh_opt.policies import get
from sh_opt.policies._mcts_replan import RootReplan
from sh_opt.policies._order_replan import replan_cost
from sh_opt.policies._order_skip import SkipOrder
from sh_opt.simulate import sample_arrangements


def _instance(seed: int, n_nodes: int, n_objects: int, multi: bool) -> sh_opt.Instance:
    """Random costs (asymmetric closure), objects at 1-3 placements, some of two nodes."""
    rng = np.random.default_rng(seed)
    m = rng.uniform(1, 20, (n_nodes, n_nodes)).round(1)
    np.fill_diagonal(m, 0)
    names = [str(i) for i in range(n_nodes)]
    objects = {}
    for k in range(n_objects):
        c = int(rng.integers(1, 4))
        nodes = rng.choice(np.arange(1, n_nodes), size=min(2 * c, n_nodes - 1), replace=False)
        p = rng.dirichlet(np.ones(c))
        places, used = {}, 0
        for i in range(c):
            if used >= len(nodes):
                break
            two = multi and used + 2 <= len(nodes) and rng.random() < 0.4
            key = (names[nodes[used]], names[nodes[used + 1]]) if two else names[nodes[used]]
            used += 2 if two else 1
            places[key] = float(p[i])
        tot = sum(places.values())
        objects[f"o{k}"] = {key: v / tot for key, v in places.items()}
    return sh_opt.Instance.from_matrix(m, objects, name=f"replan-{seed}")


def _replay(inst, belief, order, truth, moves):
    """The re-planning policy of ``_order_replan`` replayed with the real belief update."""
    cost = np.ascontiguousarray(inst.cost, dtype=float)
    b, total = belief, 0.0
    rest = [int(x) for x in order]
    while not b.done:
        j = next(x for x in rest if b.p_any[x] > 0)
        total += float(cost[b.node, j])
        mask = 0
        for k in b.unfound:
            if j in inst.objects[k].placements[truth[k]].nodes:
                mask |= 1 << k
        b = b.observe_mask(j, mask)
        if b.done:
            break
        after = rest[rest.index(j) + 1:]
        keep = [x for x in after if b.p_any[x] > 0]
        rest = keep
        if len(keep) < len(after) and moves > 0 and len(keep) > 1:
            rest = okern.improve_path(np.array(keep, dtype=np.int64), j, cost, moves)[0].tolist()
    return total


def _truths(inst, belief, col, truepl):
    first = np.asarray(inst.tables.first)
    out = []
    for s in range(truepl.shape[0]):
        arr = [0] * inst.n_objects
        for k in range(inst.n_objects):
            if col[k] >= 0:
                arr[k] = int(truepl[s, col[k]] - first[k])
        out.append(arr)
    return out


@settings(max_examples=40, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(seed=st.integers(0, 10_000), n_nodes=st.integers(4, 9), n_objects=st.integers(1, 4),
       multi=st.booleans(), moves=st.sampled_from([0, 1, 1000]), n_s=st.integers(1, 5))
def test_replan_cost_is_the_replayed_hunt(seed, n_nodes, n_objects, multi, moves, n_s):
    inst = _instance(seed, n_nodes, n_objects, multi)
    skip = SkipOrder(inst)
    rng = np.random.default_rng(seed + 1)
    for b in random_beliefs(inst, seed):
        order = rng.permutation(b.candidates).astype(np.int64)
        u = rng.random((n_s, inst.n_objects))
        col, truepl = skip.samples(b, u)
        got = replan_cost(order, *skip._arrays(b, col, truepl), moves)
        want = np.mean([_replay(inst, b, order, t, moves)
                        for t in _truths(inst, b, col, truepl)])
        assert got == pytest.approx(want, rel=1e-12, abs=1e-9)


@settings(max_examples=30, deadline=None)
@given(seed=st.integers(0, 10_000), n_nodes=st.integers(4, 9), n_objects=st.integers(1, 4))
def test_without_replanning_it_is_the_skip_cost(seed, n_nodes, n_objects):
    """Single-node placements and no re-optimisation: follow the order, skipping."""
    inst = _instance(seed, n_nodes, n_objects, multi=False)
    skip = SkipOrder(inst)
    rng = np.random.default_rng(seed)
    for b in random_beliefs(inst, seed):
        order = rng.permutation(b.candidates).astype(np.int64)
        arrays = skip._arrays(b, *skip.samples(b, rng.random((4, inst.n_objects))))
        assert replan_cost(order, *arrays, 0) == pytest.approx(okern.skip_cost(order, *arrays),
                                                               rel=1e-12, abs=1e-9)


def test_hand_example_replanning_takes_the_shorter_way_home():
    """Line 0-1-2-3 (cost |i - j|), start 0: object a at 1 or 3 (p 0.5 each), b certain at
    2; two samples, a at 1 and a at 3. A look at 3 that misses a eliminates 3; a find of a at 3
    makes 1 useless (dropped, the rest re-planned)."""
    x = np.arange(4.0)
    m = np.abs(x[:, None] - x[None])
    inst = sh_opt.Instance.from_matrix(m, {"a": {"1": 0.5, "3": 0.5}, "b": {"2": 1.0}},
                                       name="line")
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    skip = SkipOrder(inst)
    u = np.array([[0.25, 0.5], [0.75, 0.5]])  # a at 1, then a at 3
    arrays = skip._arrays(b, *skip.samples(b, u))
    # order 3, 1, 2: truth a at 1: 3 (3, nothing: a's place 3 eliminated), 1 (2, a found),
    # 2 (1) = 6; truth a at 3: 3 (3, a found; 1 useless, dropped: re-plan [2]) 2 (1) = 4.
    assert replan_cost(np.array([3, 1, 2]), *arrays, 1000) == pytest.approx((6 + 4) / 2)
    # order 3, 2, 1, a at 3: 3 (3), then 1 dropped, 2 (1) = 4; a at 1: 3, 2, 1 = 3 + 1 + 1 = 5
    assert replan_cost(np.array([3, 2, 1]), *arrays, 1000) == pytest.approx((5 + 4) / 2)
    # the front: 1, 2, 3; a at 1: 1, 2 = 2; a at 3: 1, 2, 3 = 3
    assert replan_cost(np.array([1, 2, 3]), *arrays, 1000) == pytest.approx((2 + 3) / 2)


@pytest.mark.parametrize("seed", range(3))
def test_root_replan_picks_the_least_value_and_keeps_the_plan_on_ties(seed):
    inst = _instance(seed, 9, 4, multi=True)
    check = RootReplan(inst, top=4, n_samples=8, seed=seed)
    for b in random_beliefs(inst, seed):
        plan = np.random.default_rng(seed).permutation(b.candidates).astype(np.int64)
        if len(plan) < 2:
            continue
        arrays = check._arrays(b)
        props = check.proposals(b, plan, arrays)
        assert props[0] == int(plan[0]) and len(set(props)) == len(props) <= 4
        assert set(props) <= set(plan.tolist())
        vals = check.values(b, plan, props, arrays)
        best = 0  # the least; ties (relative 1e-9) keep the earlier, the plan's first node
        for i in range(1, len(vals)):
            if vals[i] < vals[best] - 1e-9 * (1.0 + abs(vals[best])):
                best = i
        assert check.choose(b, plan) == props[best]
        assert vals[best] <= min(vals) + 1e-9 * (1.0 + abs(min(vals)))
        assert RootReplan(inst, top=1, n_samples=8, seed=seed).choose(b, plan) == int(plan[0])


def test_mcts_root_replan_is_deterministic_and_evaluable():
    """A function of the belief key: two prepared copies decide alike along hunts, and the
    exact evaluation equals the mean over all arrangements weighted by their probability."""
    inst = sh_opt.generate(10, n_objects=3, seed=2, max_locations=3)
    arrs = sample_arrangements(inst, 6, 0)
    runs = []
    for _ in range(2):
        pol = get("mcts", estimator="plan", tree=False, root_replan=3, replan_samples=16)
        pol.prepare(inst)
        runs.append(sh_opt.simulate(inst, [pol], arrangements=arrs).cost.tolist())
        assert pol.deterministic and pol.info()["root_replan"]["checked"] > 0
    assert runs[0] == runs[1]
    pol = get("mcts", estimator="plan", tree=False, root_replan=3, replan_samples=16)
    ev = sh_opt.evaluate(inst, pol, distribution=False)
    every = list(itertools.product(*[range(len(o.placements)) for o in inst.objects]))
    prob = [math.prod(o.placements[j].prob for o, j in zip(inst.objects, arr, strict=True))
            for arr in every]
    pol.prepare(inst)
    costs = sh_opt.simulate(inst, [pol], arrangements=np.array(every)).cost.to_numpy()
    assert ev.expected_cost == pytest.approx(float(np.dot(prob, costs)), rel=1e-9)


def test_root_replan_settings_are_checked():
    with pytest.raises(ValueError, match="root_replan=-1"):
        get("mcts", root_replan=-1)
    with pytest.raises(ValueError, match="replan_samples=0"):
        get("mcts", root_replan=2, replan_samples=0)
    with pytest.raises(ValueError, match="unknown depth"):
        get("mcts", root_replan=2, replan_params={"depth": 3})
    inst = sh_opt.generate(8, n_objects=3, seed=0)
    with pytest.raises(PolicyError, match="root_replan needs"):
        get("mcts", root_replan=2).prepare(inst)  # 8 nodes: open-loop leaves and the tree


def test_start_moves_zero_continues_with_the_plan_itself():
    """``start_moves=0``: each proposal ``a`` continues with the plan without ``a``, as it is;
    ``nearest=0``: the proposals come from the plan's front only."""
    inst = _instance(5, 9, 4, multi=True)
    check = RootReplan(inst, top=9, n_samples=8, seed=1, start_moves=0, nearest=0)
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    plan = np.random.default_rng(0).permutation(b.candidates).astype(np.int64)
    arrays = check._arrays(b)
    props = check.proposals(b, plan, arrays)
    assert set(props) == set(plan[:8].tolist())
    vals = check.values(b, plan, props, arrays)
    for a, v in zip(props, vals, strict=True):
        order = np.concatenate([[a], plan[plan != a]]).astype(np.int64)
        assert v == pytest.approx(replan_cost(order, *arrays, check.moves), rel=1e-12)
