"""``repair_cost`` (front moves of an inherited ``plan`` order) and ``mcts``'s new options."""

from __future__ import annotations

import numpy as np
import pytest

import sh_opt
from sh_opt.belief import Belief
from sh_opt.policies import get
from sh_opt.policies._mcts_plan import PlanLeaf


def leaf_and_belief(seed: int):
    inst = sh_opt.generate(14, n_objects=5, min_locations=1, max_locations=3, seed=seed)
    base = get("salesman-replan")
    base.prepare(inst)
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    return inst, PlanLeaf(inst, base, 0), b


def front_moves(order: np.ndarray, horizon: int) -> list[np.ndarray]:
    out = [order]
    for j in range(1, min(horizon, len(order) - 1) + 1):
        out.append(np.concatenate([order[:j + 1][::-1], order[j + 1:]]))
    for j in range(1, min(horizon, len(order) - 1) + 1):
        out.append(np.concatenate([[order[j]], order[:j], order[j + 1:]]))
    return out


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("horizon", [1, 3, 50])
def test_repair_is_the_best_front_move_by_brute_force(seed: int, horizon: int) -> None:
    from sh_opt.policies import _mcts_kernels as kern

    inst, leaf, b = leaf_and_belief(seed)
    rng = np.random.default_rng(seed)
    order = rng.permutation(b.candidates).astype(np.int64)
    values = [leaf._score(b, o)[0] for o in front_moves(order, horizon)]
    out = np.empty(len(order), dtype=np.int64)
    unf = np.array(b.unfound, dtype=np.int64)
    got, kept = kern.repair_cost(order, b.node, leaf.cost, leaf.np_ptr, leaf.np_pl,
                                 leaf.pl_obj, b.placement_posterior, unf, leaf.n_obj, horizon,
                                 out)
    assert got == pytest.approx(min(values), rel=1e-12)
    assert got <= values[0] + 1e-9
    assert leaf._score(b, out[:kept])[0] == pytest.approx(got, rel=1e-12)  # the kept order


def test_child_repairs_only_off_the_first_node() -> None:
    inst, leaf, b = leaf_and_belief(0)
    base = get("salesman-replan")
    base.prepare(inst)
    rep = PlanLeaf(inst, base, 0, repair=5)
    _, order = leaf.root(b)
    on = b.observe_mask(int(order[0]), 0)
    assert rep.child(on, order)[0] == pytest.approx(leaf.child(on, order)[0])
    off = b.observe_mask(int(order[-1]), 0)
    assert rep.child(off, order)[0] <= leaf.child(off, order)[0] + 1e-9


def test_mcts_options_refused_and_deterministic() -> None:
    with pytest.raises(ValueError, match="leaf_repair"):
        get("mcts", leaf_repair=-1)
    with pytest.raises(ValueError, match="decision"):
        get("mcts", decision="best")
    inst = sh_opt.generate(14, n_objects=5, min_locations=1, max_locations=3, seed=4)
    for kw in ({"leaf_repair": 5, "estimator": "plan"}, {"decision": "visits"}):
        e1 = sh_opt.evaluate(inst, get("mcts", n_simulations=30, **kw), distribution=False)
        e2 = sh_opt.evaluate(inst, get("mcts", n_simulations=30, **kw), distribution=False)
        assert e1.expected_cost == e2.expected_cost
