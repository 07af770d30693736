"""The Bayes-optimal policy (``sh_opt.solve``, policy ``optimal``) against independent checks.

The independent references here use only :class:`~sh_opt.belief.Belief` (the one place of
Bayes' rule): a brute-force optimum by full enumeration of the decision tree (no memo), an
exact evaluation of the returned policy through belief states, and the exact expected offline
optimum by enumeration of arrangements and visiting orders.
"""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt import Instance, PolicyError, SolveStatus, solve
from sh_opt.belief import Belief, mask_posterior, outcome_distribution
from sh_opt.exact._problem import Problem, SearchConfig
from sh_opt.exact.solve import SolveResult

LINE3 = [[0, 1, 2], [1, 0, 1], [2, 1, 0]]
#: The search alone (no subset tables, which solve these small instances outright).
NO_TABLES = SearchConfig(max_table_entries=0)


# ---------------------------------------------------------------------- references
def _after_start(inst: Instance) -> list[tuple[float, Belief]]:
    b0 = Belief.prior(inst)
    return [(p, b0.observe_mask(inst.start, f)) for p, f in outcome_distribution(b0, inst.start)]


def brute_force_value(inst: Instance, belief: Belief) -> float:
    """Optimal expected remaining cost by full enumeration of the decision tree (no memo)."""
    if belief.done:
        return 0.0
    return min(
        inst.cost[belief.node, m]
        + sum(p * brute_force_value(inst, belief.observe_mask(int(m), f))
              for p, f in outcome_distribution(belief, int(m)))
        for m in belief.candidates
    )


def brute_force_optimum(inst: Instance) -> float:
    """The optimum from the start (the start is observed first, for free)."""
    return sum(p * brute_force_value(inst, b) for p, b in _after_start(inst))


def policy_value(inst: Instance, policy, belief: Belief) -> float:
    """Exact expected remaining cost of ``policy`` from ``belief``, through Belief states."""
    if belief.done:
        return 0.0
    m = policy.choose(belief)
    assert belief.p_any[m] > 0, "the policy moved to a node with nothing to find"
    return inst.cost[belief.node, m] + sum(
        p * policy_value(inst, policy, belief.observe_mask(m, f))
        for p, f in outcome_distribution(belief, m)
    )


def expected_offline(inst: Instance) -> float:
    """E over arrangements of the shortest path from the start that sees every object."""
    total = 0.0
    for arr in itertools.product(*(range(len(o.placements)) for o in inst.objects)):
        prob = math.prod(o.placements[j].prob for o, j in zip(inst.objects, arr, strict=True))
        sets = [set(o.placements[j].nodes) for o, j in zip(inst.objects, arr, strict=True)]
        best = math.inf
        for order in itertools.permutations(range(len(sets))):
            for nodes in itertools.product(*(sorted(sets[k]) for k in order)):
                here, cost, seen = inst.start, 0.0, set()
                for k, n in zip(order, nodes, strict=True):
                    if inst.start in sets[k] or k in seen:
                        continue
                    cost += inst.cost[here, n]
                    here = n
                    seen |= {q for q in range(len(sets)) if n in sets[q]}
                best = min(best, cost)
        total += prob * best
    return total


@st.composite
def tiny_instances(draw, max_nodes: int = 5, max_objects: int = 3) -> Instance:
    """Random small instances: non-metric and asymmetric costs, multi-node and overlapping
    placements, any start."""
    n = draw(st.integers(2, max_nodes))
    upper = draw(st.lists(st.integers(1, 9), min_size=n * n, max_size=n * n))
    m = np.array(upper, dtype=float).reshape(n, n)
    if draw(st.booleans()):  # symmetric; else a directed (asymmetric) matrix
        m = np.triu(m, 1)
        m = m + m.T
    np.fill_diagonal(m, 0.0)
    objects = []
    for k in range(draw(st.integers(1, max_objects))):
        sets = draw(st.lists(
            st.frozensets(st.integers(0, n - 1), min_size=1, max_size=2),
            min_size=1, max_size=3, unique=True,
        ))
        weights = draw(st.lists(st.integers(1, 5), min_size=len(sets), max_size=len(sets)))
        objects.append({
            "name": f"o{k}",
            "placements": [
                {"nodes": [str(i) for i in sorted(s)], "p": w / sum(weights)}
                for s, w in zip(sets, weights, strict=True)
            ],
        })
    return Instance.from_dict({
        "nodes": [str(i) for i in range(n)], "start": str(draw(st.integers(0, n - 1))),
        "costs": {"type": "matrix", "matrix": m.tolist()}, "objects": objects,
    })


PROPERTY = settings(max_examples=60, deadline=None,
                    suppress_health_check=[HealthCheck.too_slow])


# ---------------------------------------------------------------------- hand-computed values
def test_solve_line_of_three_nodes_by_hand():
    """Mug at 1 or 2 (1/2 each) on a line 0-1-2: look at 1 first, 1 + 1/2 = 1.5."""
    inst = Instance.from_matrix(LINE3, {"mug": {"1": 0.5, "2": 0.5}})
    res = solve(inst)
    assert res.status is SolveStatus.OPTIMAL
    assert res.expected_cost == pytest.approx(1.5, rel=1e-12)
    assert res.lower_bound == pytest.approx(1.5, rel=1e-12)
    assert res.gap == 0.0
    assert res.policy.choose(_after_start(inst)[0][1]) == 1


def test_solve_goes_far_first_when_the_far_node_is_likely():
    """Mug at 1 w.p. 0.1, at 2 w.p. 0.9 (costs 0-1: 1, 0-2: 1.5, 1-2: 1): 2 first costs
    1.5 + 0.1 = 1.6, 1 first costs 1 + 0.9 = 1.9."""
    inst = Instance.from_matrix([[0, 1, 1.5], [1, 0, 1], [1.5, 1, 0]],
                                {"mug": {"1": 0.1, "2": 0.9}})
    res = solve(inst)
    assert res.expected_cost == pytest.approx(1.6, rel=1e-12)
    assert res.policy.choose(_after_start(inst)[0][1]) == 2


def test_object_at_the_start_costs_nothing():
    """An object certainly at the start is found by the free first look: value 0."""
    inst = Instance.from_matrix(LINE3, {"mug": {"0": 1.0}})
    res = solve(inst)
    assert res.expected_cost == 0.0 and res.status is SolveStatus.OPTIMAL


def test_two_objects_by_hand():
    """Cup at 1 for sure, mug at 1 or 2 (1/2 each) on the line: 1, then 1 more if the mug is
    not at 1: 1.5; adapting matters nowhere here, so the offline optimum is 1.5 as well."""
    inst = Instance.from_matrix(LINE3, {"cup": {"1": 1.0}, "mug": {"1": 0.5, "2": 0.5}})
    assert solve(inst).expected_cost == pytest.approx(1.5, rel=1e-12)
    assert expected_offline(inst) == pytest.approx(1.5)



def test_an_outcome_whose_probability_rounds_to_one_is_certain():
    """Mug at 1 w.p. 1 (and at 2 w.p. 1e-18, lost in rounding), cup at 1 or 2: seeing the mug
    at 1 is certain, as in Belief's outcomes (no zero-probability branch, no division by
    zero); 1, then 1 more half of the time: 1.5, as the brute-force tree says."""
    inst = Instance.from_matrix(LINE3, {"mug": {"1": 1.0, "2": 1e-18},
                                        "cup": {"1": 0.5, "2": 0.5}})
    res = solve(inst)
    assert res.status is SolveStatus.OPTIMAL
    assert res.expected_cost == pytest.approx(1.5, rel=1e-12)
    assert brute_force_optimum(inst) == pytest.approx(1.5, rel=1e-12)


def test_zero_cost_edges_are_shortcuts():
    """Edges 0-1 of cost 0 and 1-2 of cost 1 (0-2 costs 5), mug at 2: the optimum walks
    0-1-2 for 1, and every exact value uses that closure (a zero-cost edge was once lost,
    leaving 5 and a solver whose bounds assume a metric)."""
    inst = Instance.from_matrix([[0, 0, 5], [0, 0, 1], [5, 1, 0]], {"mug": {"2": 1.0}})
    assert inst.cost[0, 2] == 1.0
    assert solve(inst).expected_cost == pytest.approx(1.0)
    assert sh_opt.evaluate(inst, "proximity").expected_cost == pytest.approx(1.0)

# ---------------------------------------------------------------------- cross-checks
@PROPERTY
@given(tiny_instances())
def test_solve_equals_brute_force_enumeration_of_the_decision_tree(inst):
    """The solver's optimum equals the optimum of the full decision tree."""
    res = solve(inst)
    assert res.status is SolveStatus.OPTIMAL
    assert res.expected_cost == pytest.approx(brute_force_optimum(inst), rel=1e-9, abs=1e-12)


@PROPERTY
@given(tiny_instances())
def test_returned_policy_has_the_reported_value_through_beliefs(inst):
    """The policy's exact value, evaluated independently through Belief states, is value."""
    res = solve(inst)
    ev = sum(p * policy_value(inst, res.policy, b) for p, b in _after_start(inst))
    assert ev == pytest.approx(res.expected_cost, rel=1e-9, abs=1e-12)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(tiny_instances(max_nodes=4, max_objects=3))
def test_optimal_between_offline_optimum_and_every_policy(inst):
    """offline optimum <= optimal <= every registered policy's exact value."""
    value = solve(inst).expected_cost
    assert expected_offline(inst) <= value * (1 + 1e-9) + 1e-12
    assert sh_opt.evaluate(inst, "offline-optimal").expected_cost <= value * (1 + 1e-9) + 1e-12
    for name in sh_opt.policies.available():
        pol = sh_opt.policies.get(name)
        if pol.clairvoyant or name == "optimal":
            continue
        assert value <= sh_opt.evaluate(inst, name).expected_cost * (1 + 1e-9) + 1e-12, name


@PROPERTY
@given(tiny_instances(), st.integers(0, 10_000))
def test_off_tree_beliefs_are_solved_again(inst, seed):
    """From a belief the optimal policy never reaches (a random walk), the policy's move
    is optimal: its value from there equals the brute-force optimum from there."""
    rng = np.random.default_rng(seed)
    belief = _after_start(inst)[0][1]
    for _ in range(rng.integers(0, 3)):
        if belief.done:
            break
        m = int(rng.choice(belief.candidates))
        outs = outcome_distribution(belief, m)
        belief = belief.observe_mask(m, outs[int(rng.integers(len(outs)))][1])
    if belief.done:
        return
    pol = solve(inst).policy
    assert policy_value(inst, pol, belief) == pytest.approx(
        brute_force_value(inst, belief), rel=1e-9, abs=1e-12)



def test_off_tree_moves_leave_a_limited_policy_its_reported_value():
    """A limited solve's policy asked about beliefs off its tree (random moves; each is solved
    again) still has the exact value solve() reported: re-solving adds moves, it does not
    replace the ones that value was computed for (here it did, and the value changed)."""
    inst = sh_opt.generate(11, n_objects=4, min_locations=2, max_locations=3, seed=34,
                           exclude_start=True)
    res = solve(inst, max_states=50, config=NO_TABLES)
    assert res.status is SolveStatus.STATE_LIMIT
    rng = np.random.default_rng(34)
    for _ in range(5):
        b = _after_start(inst)[0][1]
        for _ in range(int(rng.integers(1, 4))):
            if b.done:
                break
            m = int(rng.choice(b.candidates))
            outs = outcome_distribution(b, m)
            b = b.observe_mask(m, outs[int(rng.integers(len(outs)))][1])
        if not b.done:
            res.policy.choose(b)
    ev = sum(p * policy_value(inst, res.policy, b) for p, b in _after_start(inst))
    assert ev == pytest.approx(res.expected_cost, rel=1e-9)

def test_paper_rule_instances_match_a_memoised_belief_dp():
    """Generated 7-node paper-rule instances: the solver equals a plain memoised DP."""
    for seed in range(3):
        inst = sh_opt.generate(7, n_objects=3, seed=seed)
        memo: dict = {}

        def value(b: Belief, memo=memo, inst=inst) -> float:
            if b.done:
                return 0.0
            if b.key not in memo:
                memo[b.key] = min(
                    inst.cost[b.node, m] + sum(p * value(b.observe_mask(int(m), f))
                                               for p, f in outcome_distribution(b, int(m)))
                    for m in b.candidates)
            return memo[b.key]

        ref = sum(p * value(b) for p, b in _after_start(inst))
        assert solve(inst).expected_cost == pytest.approx(ref, rel=1e-9)


# ---------------------------------------------------------------------- bounds
@PROPERTY
@given(tiny_instances(), st.integers(0, 10_000))
def test_state_bounds_never_exceed_the_optimum(inst, seed):
    """Every lower bound of a state is at most the brute-force optimum from that state."""
    from sh_opt.exact.bounds import distance_bound, pair_bound, state_bound

    rng = np.random.default_rng(seed)
    prob = Problem(inst)
    pb, sc = prob.pb, prob.sc
    belief = _after_start(inst)[int(rng.integers(len(_after_start(inst))))][1]
    while not belief.done:
        cur, visited, found = prob.state(belief.node, belief.visited, belief.found)
        post = np.zeros(len(pb.pl_obj))
        mask_posterior(pb.pl_obj, pb.pl_prob, pb.pl_mask, visited, found,
                       np.zeros(inst.n_objects), post)
        opt = brute_force_value(inst, belief)
        for h in (
            state_bound(cur, post, found, pb, sc),
            distance_bound(cur, post, pb.pl_obj, pb.pl_dist, found, inst.n_objects,
                           sc.sort_buf, sc.cdf),
            pair_bound(cur, post, pb.obj_first, pb.obj_count, pb.pair_path, found, inst.n_objects),
        ):
            assert h <= opt * (1 + 1e-9) + 1e-12
        m = int(rng.choice(belief.candidates))
        outs = outcome_distribution(belief, m)
        belief = belief.observe_mask(m, outs[int(rng.integers(len(outs)))][1])


@PROPERTY
@given(tiny_instances(), st.integers(0, 10_000))
def test_mask_posterior_is_the_belief_posterior(inst, seed):
    """The bitmask form of Bayes' rule gives Belief.placement_posterior."""
    rng = np.random.default_rng(seed)
    prob = Problem(inst)
    belief = _after_start(inst)[0][1]
    while not belief.done:
        _, visited, found = prob.state(belief.node, belief.visited, belief.found)
        post = np.zeros(len(prob.pb.pl_obj))
        mask_posterior(prob.pb.pl_obj, prob.pb.pl_prob, prob.pb.pl_mask, visited, found,
                       np.zeros(inst.n_objects), post)
        np.testing.assert_allclose(post, belief.placement_posterior, rtol=1e-12, atol=1e-15)
        m = int(rng.choice(belief.candidates))
        outs = outcome_distribution(belief, m)
        belief = belief.observe_mask(m, outs[int(rng.integers(len(outs)))][1])


# ---------------------------------------------------------------------- limits
def _medium() -> Instance:
    return sh_opt.generate(13, n_objects=4, min_locations=2, max_locations=3, seed=3,
                           exclude_start=True, disjoint=True)


@pytest.mark.parametrize("max_states", [0, 1, 5, 40])
def test_state_budget_gives_certified_bounds(max_states):
    """A tiny expansion budget stops the search: status STATE_LIMIT, lower <= optimum <=
    value, and value is the exact value of the returned policy."""
    inst = _medium()
    opt = solve(inst).expected_cost
    res = solve(inst, max_states=max_states, config=NO_TABLES)
    assert res.status is SolveStatus.STATE_LIMIT
    assert res.lower_bound <= opt * (1 + 1e-9)
    assert opt <= res.expected_cost * (1 + 1e-9)
    assert res.gap > 0
    ev = sum(p * policy_value(inst, res.policy, b) for p, b in _after_start(inst))
    assert ev == pytest.approx(res.expected_cost, rel=1e-9)


def test_zero_time_limit_returns_the_incumbent_with_a_bound():
    """time_limit=0 expands nothing beyond the first state; the bounds are still certified."""
    inst = _medium()
    opt = solve(inst).expected_cost
    res = solve(inst, time_limit=0, config=NO_TABLES)
    assert res.status is SolveStatus.TIME_LIMIT
    assert 0 < res.lower_bound <= opt * (1 + 1e-9) <= res.expected_cost * (1 + 1e-9)
    assert res.expected_cost <= res.incumbent * (1 + 1e-12)


def test_memory_limit_gives_certified_bounds():
    """A memo table that may not grow: status MEMORY_LIMIT, lower <= optimum <= value."""
    inst = sh_opt.generate(16, n_objects=5, min_locations=3, max_locations=3, seed=0,
                           exclude_start=True, disjoint=True)
    opt = solve(inst).expected_cost
    res = solve(inst, max_memory_bytes=0)
    assert res.status is SolveStatus.MEMORY_LIMIT
    assert res.lower_bound <= opt * (1 + 1e-9) <= res.expected_cost * (1 + 1e-9)
    assert res.gap > 0
    ev = sum(p * policy_value(inst, res.policy, b) for p, b in _after_start(inst))
    assert ev == pytest.approx(res.expected_cost, rel=1e-9)


def test_an_infinite_time_limit_is_no_limit():
    """time_limit=inf searches to the optimum (it crashed converting rate * inf to an int
    once the search needed more than one run)."""
    inst = sh_opt.generate(19, n_objects=6, min_locations=3, max_locations=3, seed=0,
                           exclude_start=True, disjoint=True)
    res = solve(inst, time_limit=math.inf, max_states=40_000, config=NO_TABLES)
    assert res.status is SolveStatus.STATE_LIMIT
    assert res.states_expanded >= 40_000

def test_enough_budget_reaches_the_optimum():
    """With a budget above the expansions it needs, a limited solve is optimal."""
    inst = _medium()
    full = solve(inst, config=NO_TABLES)
    res = solve(inst, max_states=10 * full.states_expanded + 10, time_limit=600,
                config=NO_TABLES)
    assert res.status is SolveStatus.OPTIMAL
    assert res.expected_cost == pytest.approx(full.expected_cost, rel=1e-9)


# ---------------------------------------------------------------------- the policy
def test_optimal_policy_drives_a_session_and_hunts():
    """Through the registry: a stepping session and run_hunt finish every arrangement, and
    the exact evaluation of the registered policy equals solve().expected_cost."""
    inst = sh_opt.generate(8, n_objects=3, seed=5)
    res = solve(inst)
    assert sh_opt.evaluate(inst, "optimal").expected_cost == pytest.approx(res.expected_cost,
                                                                           rel=1e-9)
    s = sh_opt.start(inst, res.policy)
    arrangement = tuple(0 for _ in inst.objects)
    while not s.done:
        node = s.next_node()
        i = inst.node_index[node]
        seen = [o.name for o, j in zip(inst.objects, arrangement, strict=True)
                if i in o.placements[j].nodes]
        s.observe(node, seen)
    rec = sh_opt.run_hunt(inst, res.policy, arrangement)
    assert rec.cost == pytest.approx(s.travelled)


def test_walk_gives_the_direct_optimum_on_a_map():
    """On a map with shortest paths through other nodes, solve(movement='walk') gives the
    direct optimum, which is also the walk optimum (tests/exact/test_walk_optimum.py)."""
    inst = Instance.from_edges([("a", "b", 1), ("b", "c", 1)], {"mug": {"c": 1.0}}, start="a")
    assert solve(inst, movement="walk").expected_cost == pytest.approx(2.0)
    metric = Instance.from_matrix(LINE3, {"mug": {"1": 0.5, "2": 0.5}})
    assert solve(metric, movement="walk").expected_cost == pytest.approx(1.5)


def test_walk_hunts_on_a_map_still_finish():
    """Under 'walk' on an incomplete map the policy re-solves at off-support nodes."""
    inst = Instance.from_edges([("a", "b", 1), ("b", "c", 1), ("b", "d", 2)],
                               {"mug": {"c": 0.5, "d": 0.5}}, start="a")
    ev = sh_opt.evaluate(inst, "optimal", movement="walk")
    assert ev.expected_cost == pytest.approx(2 + 0.5 * 3)  # a-b-c, then c-b-d


def test_bad_limits_and_results_are_refused():
    """Negative limits and inconsistent results raise errors naming the value."""
    inst = Instance.from_matrix(LINE3, {"mug": {"1": 0.5, "2": 0.5}})
    with pytest.raises(ValueError, match="time_limit"):
        solve(inst, time_limit=-1)
    with pytest.raises(ValueError, match="time_limit = nan"):
        solve(inst, time_limit=math.nan)
    res = solve(inst)
    with pytest.raises(ValueError, match="runtime_s"):
        SolveResult(**{**res.__dict__, "runtime_s": -1.0})
    with pytest.raises(ValueError, match="exceeds"):
        SolveResult(**{**res.__dict__, "lower_bound": 2.0})
    with pytest.raises(PolicyError, match="prepared"):
        res.policy.choose(Belief.prior(Instance.from_matrix(LINE3, {"mug": {"2": 1.0}})))
    crowd = Instance.from_matrix([[0, 1], [1, 0]], {f"o{k}": {"1": 1.0} for k in range(13)})
    with pytest.raises(PolicyError, match="13 objects may be seen at node '1'; at most 12"):
        solve(crowd)


# ---------------------------------------------------------------------- CLI
def test_cli_optimize_prints_json_with_bounds(tmp_path, capsys):
    """`sh-opt optimize PATH --json` prints the status, the value and the certified bound."""
    import json

    from sh_opt.cli import main

    path = tmp_path / "line.json"
    sh_opt.write(Instance.from_matrix(LINE3, {"mug": {"1": 0.5, "2": 0.5}}, name="line"), path)
    assert main(["optimize", str(path), "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    assert rec["status"] == "optimal" and rec["method"] == "exact"
    assert rec["expected_cost"] == pytest.approx(1.5) and rec["lower_bound"] == pytest.approx(1.5)


def test_cli_optimize_under_walk_on_a_map(tmp_path, capsys):
    """`--movement walk` on an incomplete map gives the optimum (a - b - c: cost 2)."""
    import json

    from sh_opt.cli import main

    path = tmp_path / "map.json"
    inst = Instance.from_edges([("a", "b", 1), ("b", "c", 1)], {"mug": {"c": 1.0}}, start="a")
    sh_opt.write(inst, path)
    assert main(["optimize", str(path), "--movement", "walk", "--json"]) == 0
    rec = json.loads(capsys.readouterr().out)
    rec = rec[0] if isinstance(rec, list) else rec
    assert rec["expected_cost"] == pytest.approx(2.0)


def test_registry_policy_with_a_budget_is_still_exact_about_itself():
    """get('optimal', max_states=3) solves within the budget when prepared; the exact
    evaluation of that policy is the value its solve reported, and its settings round-trip."""
    inst = _medium()
    pol = sh_opt.policies.get("optimal", max_states=3, config=NO_TABLES)
    assert pol.get_params() == {"time_limit": None, "max_states": 3, "config": NO_TABLES}
    value = sh_opt.evaluate(inst, pol).expected_cost
    assert pol.info()["status"] == "state-limit"
    assert value == pytest.approx(pol.info()["expected_cost"], rel=1e-9)
    assert value >= solve(inst).expected_cost * (1 - 1e-9)


# ---------------------------------------------------------------------- subset tables
@PROPERTY
@given(tiny_instances(max_objects=4), st.integers(0, 10_000), st.integers(2, 3))
def test_subset_tables_bound_and_are_exact_on_their_objects(inst, seed, k):
    """table_bound from random reachable states: never above the brute-force optimum, and
    equal to it when every unfound object is in one tabled subset."""
    from sh_opt.exact.tablebase import table_bound

    rng = np.random.default_rng(seed)
    prob = Problem(inst, config=SearchConfig(max_table_k=k))
    prob.ensure_tables()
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
@given(tiny_instances(max_nodes=6, max_objects=4), st.sampled_from([0, 2, 3]), st.booleans(),
       st.sampled_from([None, 0, 4]))
def test_solve_with_partial_tables_equals_brute_force(inst, k, lazy, gap):
    """Search plus subset tables of size k (0: none), with or without lazy child bounds and
    with state_bound at every state (gap None), above k unfound objects (0) or the default,
    gives the brute-force optimum, and the returned policy has the reported value through
    Belief states."""
    res = solve(inst, config=SearchConfig(max_table_k=k, lazy_bounds=lazy,
                                          state_bound_gap=gap) if k else NO_TABLES)
    assert res.status is SolveStatus.OPTIMAL
    assert res.expected_cost == pytest.approx(brute_force_optimum(inst), rel=1e-9, abs=1e-12)
    ev = sum(p * policy_value(inst, res.policy, b) for p, b in _after_start(inst))
    assert ev == pytest.approx(res.expected_cost, rel=1e-9, abs=1e-12)


def test_table_plan_respects_the_budget_and_the_time():
    """plan_subsets takes the largest k whose tables fit the entries and time budgets."""
    from sh_opt.exact.tablebase import BUILD_RATE, plan_subsets

    radix = [8] * 6  # 3 single-node placements: 7 possible patterns + found
    k, subs = plan_subsets(radix, list(range(6)), 19, 10**12)
    assert k == 6 and len(subs) == 1
    k, subs = plan_subsets(radix, list(range(6)), 19, 19 * 8**4 * 15)
    assert k == 4 and len(subs) == 15
    k, _ = plan_subsets(radix, list(range(6)), 19, 10**12, max_seconds=19 * 8**3 * 20 * 9
                        / BUILD_RATE)
    assert k == 3
    assert plan_subsets(radix, list(range(6)), 19, 10) == (0, [])
    assert plan_subsets([8] * 21, list(range(21)), 19, 10**12) == (0, [])


def test_an_8x3_hunt_is_certified_with_tables():
    """hard-8x3-like at 4 objects x 3 (fast): the tables solve it with no search at all."""
    inst = sh_opt.generate(13, n_objects=4, min_locations=3, max_locations=3, seed=0,
                           exclude_start=True, disjoint=True)
    res = solve(inst)
    assert res.status is SolveStatus.OPTIMAL and res.table_k == 4
    assert res.expected_cost == pytest.approx(solve(inst, config=NO_TABLES).expected_cost,
                                              rel=1e-9)


# ---------------------------------------------------------------------- result and files
def test_solve_result_vocabulary():
    """expected_cost (value deprecated), the one SolveStatus, to_dict names, a short repr."""
    import json

    from sh_opt.status import SolveStatus as TheStatus

    inst = Instance.from_matrix(LINE3, {"mug": {"1": 0.5, "2": 0.5}}, name="line")
    res = solve(inst)
    assert sh_opt.exact.SolveStatus is TheStatus and res.status is TheStatus.OPTIMAL
    with pytest.warns(DeprecationWarning, match="expected_cost"):
        assert res.value == res.expected_cost == pytest.approx(1.5)
    d = res.to_dict()
    assert json.loads(json.dumps(d)) == d
    assert d["expected_cost"] == pytest.approx(1.5) and d["status"] == "optimal"
    assert {"instance", "lower_bound", "gap", "runtime_s", "states_expanded"} <= set(d)
    assert "value" not in d and "solve_time_s" not in d
    assert repr(res).startswith("SolveResult('line', status='optimal', expected_cost=1.5")
    assert len(repr(res)) < 160
    assert repr(res.table) == "PolicyTable('line', 3 states)" or "PolicyTable('line'" in repr(
        res.table)


def test_policy_save_load_round_trip(tmp_path):
    """A saved policy loads (with or without the instance), plays the same moves, keeps its
    numbers, and refuses an instance with other content."""
    from sh_opt.policies.optimal import OptimalPolicy

    inst = _medium()
    res = solve(inst, max_states=30, config=NO_TABLES)
    path = tmp_path / "medium.policy.npz"
    res.save_policy(path)
    for loaded in (OptimalPolicy.load(path), OptimalPolicy.load(path, inst)):
        ev = sum(p * policy_value(loaded.instance_, loaded, b)
                 for p, b in _after_start(loaded.instance_))
        assert ev == pytest.approx(res.expected_cost, rel=1e-9)
        assert loaded.info()["status"] == "state-limit"
        assert loaded.info()["expected_cost"] == pytest.approx(res.expected_cost)
    # the same content in another object is accepted; other content is refused
    same = Instance.from_dict(inst.to_dict())
    pol = OptimalPolicy.load(path)
    pol.prepare(same)
    assert sh_opt.evaluate(same, pol).expected_cost == pytest.approx(res.expected_cost,
                                                                    rel=1e-9)
    other = sh_opt.generate(13, n_objects=4, min_locations=2, max_locations=3, seed=4,
                            exclude_start=True, disjoint=True)
    with pytest.raises(PolicyError, match="another instance"):
        OptimalPolicy.load(path, other)
    with pytest.raises(PolicyError, match="other content"):
        OptimalPolicy.load(path).prepare(other)
    # the policy's own save, and a file that is not a policy
    pol.save(tmp_path / "again.npz")
    assert OptimalPolicy.load(tmp_path / "again.npz").table_.actions == pol.table_.actions
    bad = tmp_path / "bad.npz"
    bad.write_bytes(b"not a policy")
    with pytest.raises(PolicyError, match="not an sh_opt policy file"):
        OptimalPolicy.load(bad)
    with pytest.raises(PolicyError, match="not prepared"):
        OptimalPolicy().save(tmp_path / "x.npz")


def test_a_loaded_policy_drives_a_session(tmp_path):
    """sh_opt.start with a loaded policy hunts to the end on its instance, at the cost
    run_hunt gives for that arrangement."""
    from sh_opt.policies.optimal import OptimalPolicy

    inst = sh_opt.generate(8, n_objects=3, seed=5)
    solve(inst).save_policy(tmp_path / "p.npz")
    pol = OptimalPolicy.load(tmp_path / "p.npz", inst)
    arrangement = tuple(0 for _ in inst.objects)
    s = sh_opt.start(inst, pol)
    steps = 0
    while not s.done:
        i = inst.node_index[s.next_node()]
        s.observe(i, [o.name for o, j in zip(inst.objects, arrangement, strict=True)
                      if i in o.placements[j].nodes])
        steps += 1
        assert steps <= inst.n_nodes
    assert sh_opt.run_hunt(inst, pol, arrangement).cost > 0


def test_a_time_limit_caps_the_tables():
    """time_limit=0 builds no table (its estimated time does not fit) and still ends with a
    certified bound; without a limit the same hunt is tabled whole."""
    inst = _medium()
    res = solve(inst, time_limit=0)
    assert res.table_k == 0 and res.status is SolveStatus.TIME_LIMIT
    full = solve(inst)
    assert full.table_k == 4 and full.status is SolveStatus.OPTIMAL
    assert res.lower_bound <= full.expected_cost * (1 + 1e-9) <= res.expected_cost * (1 + 1e-9)


def test_cli_solve_max_memory_is_the_searchs_budget(capsys):
    """`--max-memory` reaches the solver: a tiny budget ends in `memory-limit` with a certified
    bound below the optimum (4943.56, proved by `sh-opt solve` and equal to `evaluate`); a bad
    or negative size exits 2 naming the option."""
    import json

    from _paths import REPO

    from sh_opt.cli import main

    path = REPO / "instances" / "generated" / "hard-6x3-s0.json"
    assert main(["solve", str(path), "--max-memory", "1K", "--json"]) == 0
    tight = json.loads(capsys.readouterr().out)
    assert tight["status"] == "memory-limit"
    assert tight["lower_bound"] <= 4943.56 <= tight["expected_cost"]
    for bad in ("lots", "-5"):
        with pytest.raises(SystemExit) as exc:
            main(["solve", str(path), "--max-memory", bad])
        assert exc.value.code == 2
        assert "--max-memory" in capsys.readouterr().err


@PROPERTY
@given(tiny_instances(max_nodes=6, max_objects=4), st.integers(0, 10_000),
       st.sampled_from([2, 3]), st.integers(1, 30))
def test_memo_entries_bound_the_optimum_with_lazy_child_bounds(inst, seed, k, budget):
    """After a budgeted search with lazy child bounds, every memo entry met on random
    trajectories is at most the brute-force optimum of its state (pending entries, flag 2,
    and completed bounds, flag 0) or equal to it (exact entries, flag 1)."""
    from sh_opt.exact._problem import _kernel, _Table

    K = _kernel()
    prob = Problem(inst, config=SearchConfig(max_table_k=k, lazy_bounds=True))
    prob.ensure_tables()
    memo = _Table()
    memo.ctr[K.C_MAX_EXPAND] = budget
    while True:
        K.search(prob.local[inst.start], 0, 0, np.inf, 0, True, prob.pb, memo.arrays, prob.sc,
                 memo.ctr)
        if not memo.ctr[K.C_FULL]:
            break
        memo.grow()
    keys, vals, flags, _ = memo.arrays
    entry = {int(q): (float(v), int(f)) for q, v, f in zip(keys, vals, flags, strict=True)
             if q != -1}
    assert set(f for _, f in entry.values()) <= {0, 1, 2}
    rng = np.random.default_rng(seed)
    start = _after_start(inst)
    belief = start[int(rng.integers(len(start)))][1]
    while not belief.done:
        cur, visited, found = prob.state(belief.node, belief.visited, belief.found)
        got = entry.get(prob.key(cur, visited, found))
        if got is not None:
            opt = brute_force_value(inst, belief)
            if got[1] == 1:
                assert got[0] == pytest.approx(opt, rel=1e-9, abs=1e-12)
            else:
                assert got[0] <= opt * (1 + 1e-9) + 1e-12
        m = int(rng.choice(belief.candidates))
        outs = outcome_distribution(belief, m)
        belief = belief.observe_mask(m, outs[int(rng.integers(len(outs)))][1])
