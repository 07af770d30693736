"""The residual hunt of a belief (``sh_opt/policies/_endgame.py``) and ``mcts``'s end-game.

The central check: the optimal expected cost of the residual hunt (``sh_opt.solve``) equals
the optimal expected cost-to-go of the original instance from the belief, computed here by an
independent brute-force Bellman recursion over the original's beliefs.
"""

from __future__ import annotations

import math

import numpy as np
import pytest

import sh_opt
from sh_opt.belief import Belief, outcome_distribution
from sh_opt.errors import PolicyError
from sh_opt.hunt import found_masks
from sh_opt.policies import get
from sh_opt.policies._endgame import EndGame, residual_belief, residual_instance
from sh_opt.simulate import sample_arrangements


def brute_force(belief: Belief, memo: dict | None = None) -> float:
    """min over moves of travel + expected cost-to-go (every candidate, exact outcomes)."""
    memo = {} if memo is None else memo
    if belief.done:
        return 0.0
    hit = memo.get(belief.key)
    if hit is not None:
        return hit
    cost = belief.instance.cost
    best = math.inf
    for a in belief.candidates.tolist():
        q = float(cost[belief.node, a])
        for p, m in outcome_distribution(belief, a):
            q += p * brute_force(belief.observe_mask(a, m), memo)
        best = min(best, q)
    memo[belief.key] = best
    return best


def shared_instance() -> sh_opt.Instance:
    """6 nodes; a two-node placement, shared nodes, a certain object, a pair certain at 5."""
    rng = np.random.default_rng(3)
    xy = rng.random((6, 2)) * 10
    m = np.linalg.norm(xy[:, None] - xy[None], axis=-1).round(2)
    return sh_opt.Instance.from_matrix(m, {
        "a": {"1": 0.5, ("2", "3"): 0.3, "4": 0.2},
        "b": {"2": 0.6, "4": 0.4},
        "c": {"3": 1.0},
        "d": {"1": 0.2, "5": 0.8},
        "e": {"5": 1.0},
    }, name="shared")


def beliefs_along(inst: sh_opt.Instance, n_hunts: int, seed: int):
    """Every belief of ``salesman-replan``'s hunts on ``n_hunts`` drawn arrangements."""
    pol = get("salesman-replan")
    pol.prepare(inst)
    out = []
    for arr in sample_arrangements(inst, n_hunts, seed):
        fm = found_masks(inst, tuple(int(j) for j in arr))
        b = Belief.prior(inst).observe_mask(inst.start, fm.get(inst.start, 0))
        while not b.done:
            out.append(b)
            a = pol.choose(b)
            b = b.observe_mask(a, fm.get(a, 0))
    return out


@pytest.mark.parametrize("merge", [True, False])
def test_residual_optimum_equals_brute_force_cost_to_go(merge: bool) -> None:
    inst = shared_instance()
    memo: dict = {}
    seen = set()
    for b in beliefs_along(inst, 6, 0):
        if b.key in seen:
            continue
        seen.add(b.key)
        res, nodes = residual_instance(b, merge=merge)
        want = brute_force(b, memo)
        got = sh_opt.solve(res).expected_cost
        assert got == pytest.approx(want, rel=1e-9, abs=1e-9), (b, want, got)
        # and the residual's own brute force (no solver involved) agrees
        assert brute_force(residual_belief(res)) == pytest.approx(want, rel=1e-9)
    assert len(seen) >= 4


def test_residual_on_generated_overlapping_instance() -> None:
    inst = sh_opt.generate(9, n_objects=4, min_locations=1, max_locations=3, seed=5)
    memo: dict = {}
    for b in beliefs_along(inst, 4, 1)[:8]:
        res, _ = residual_instance(b)
        assert sh_opt.solve(res).expected_cost == pytest.approx(brute_force(b, memo),
                                                                rel=1e-9, abs=1e-9)


def test_residual_structure() -> None:
    inst = shared_instance()
    b = Belief.prior(inst).observe_mask(inst.start, 0).observe_mask(1, 0)  # a, d not at 1
    res, nodes = residual_instance(b)
    assert nodes[0] == 1 and res.start == 0
    assert sorted(nodes[1:].tolist()) == sorted(int(c) for c in b.candidates)
    names = {o.name for o in res.objects}
    assert names == {"a", "b", "c", "d+e"}  # d became certain at 5, merged with e
    a = next(o for o in res.objects if o.name == "a")
    assert sorted(p.prob for p in a.placements) == pytest.approx([0.2 / 0.5, 0.3 / 0.5])
    assert np.allclose(res.cost, inst.cost[np.ix_(nodes, nodes)])
    unmerged, _ = residual_instance(b, merge=False)
    assert {o.name for o in unmerged.objects} == {"a", "b", "c", "d", "e"}


def test_residual_of_finished_hunt_refused() -> None:
    inst = sh_opt.Instance.from_matrix([[0, 1], [1, 0]], {"mug": {"1": 1.0}})
    b = Belief.prior(inst).observe_mask(0, 0).observe_mask(1, 1)
    with pytest.raises(PolicyError, match="over"):
        residual_instance(b)


def test_endgame_limits_and_memo() -> None:
    inst = shared_instance()
    b = Belief.prior(inst).observe_mask(inst.start, 0)
    assert EndGame(max_support=2).choose(b) is None  # 5 candidates
    assert EndGame(max_objects=2).choose(b) is None  # 5 objects (4 after merging)
    eg = EndGame()
    a = eg.choose(b)
    assert a in set(b.candidates.tolist())
    assert eg.choose(b) == a and eg.counts["decisions"] == 1
    with pytest.raises(ValueError, match="max_support"):
        EndGame(max_support=0)


def test_mcts_endgame_matches_table_rollout_on_residual_and_stays_deterministic() -> None:
    inst = shared_instance()
    pol = get("mcts", n_simulations=20, endgame_support=10)
    assert pol.deterministic
    pol.prepare(inst)
    for b in beliefs_along(inst, 3, 2):
        res, nodes = residual_instance(b)
        tr = get("table-rollout", table_entries=1 << 20)
        tr.prepare(res)
        assert pol.choose(b) == nodes[tr.choose(residual_belief(res))]
    assert pol.info()["endgame"]["decisions"] >= 1
    ev1 = sh_opt.evaluate(inst, get("mcts", n_simulations=20, endgame_support=10),
                          distribution=False)
    ev2 = sh_opt.evaluate(inst, get("mcts", n_simulations=20, endgame_support=10),
                          distribution=False)
    assert ev1.expected_cost == ev2.expected_cost
    with pytest.raises(ValueError, match="endgame_support"):
        get("mcts", endgame_support=-1)
