"""The reference hunt loop: free start observation, movement models, refusal of bad policies."""

from __future__ import annotations

import time

import numpy as np
import pytest
from conftest import all_arrangements, expected_by_enumeration
from hypothesis import given, settings
from hypothesis import strategies as st

import sh_opt
from sh_opt import HuntRecord, Instance, PolicyError, run_hunt
from sh_opt.hunt import (
    HuntStep,
    LoopGuard,
    check_movement,
    found_at,
    policy_rng,
    prepare_policy,
    sample_arrangements,
    step,
)
from sh_opt.policies import Policy, get


def prepared(name: str, inst: Instance) -> Policy:
    pol = get(name)
    pol.prepare(inst)
    return pol


class Stay(Policy):
    """Chooses the node it stands on (an invalid move)."""

    name = "test-stay"

    def choose(self, belief):
        return belief.node


class OffMap(Policy):
    """Chooses a node index that does not exist."""

    name = "test-off-map"

    def choose(self, belief):
        return self.instance_.n_nodes


class Yes(Policy):
    """Chooses ``True`` (a bool, not a node index)."""

    name = "test-yes"

    def choose(self, belief):
        return True


class PingPong(Policy):
    """Alternates between the first two nodes forever."""

    name = "test-ping-pong"

    def choose(self, belief):
        return 1 if belief.node == 0 else 0


def test_object_at_the_start_is_found_at_no_cost():
    """The start is observed for free before the first move."""
    inst = Instance.from_matrix([[0, 5], [5, 0]], {"mug": {"s": 1.0}}, nodes=["s", "t"], start="s")
    rec = run_hunt(inst, prepared("prob-prox", inst), (0,))
    assert (rec.cost, rec.path, rec.visits) == (0.0, (0,), 0)


def test_record_holds_path_cost_and_visits(box):
    """box4, box at c, probability: straight to c (prob 0.5) at cost 4."""
    rec = run_hunt(box, prepared("probability", box), (2,))
    assert rec.path == (0, 3)
    assert rec.cost == 4.0
    assert rec.visits == 1
    assert rec.decision_time_s >= 0


def test_walk_observes_the_nodes_it_passes(corr):
    """corridor, ball at b, hat at a, probability heads for b (p 0.9).

    walk: s -> a (hat seen on the way) -> b: cost 2. direct: s -> b (cost 2) sees only b,
    then back to a for the hat: cost 3.
    """
    pol = prepared("probability", corr)
    walk = run_hunt(corr, pol, (0, 0), "walk")
    direct = run_hunt(corr, pol, (0, 0), "direct")
    names = corr.nodes
    assert [names[n] for n in walk.path] == ["s", "a", "b"] and walk.cost == 2.0
    assert [names[n] for n in direct.path] == ["s", "b", "a"] and direct.cost == 3.0


def test_walk_re_decides_at_every_node(corr):
    """corridor, ball and hat at c: at a (hat missing) c becomes certain (p 1) and the walk
    turns back through s: s, a, s, c at cost 1 + 1 + 3 = 5; direct goes s, b, c: 2 + 5 = 7."""
    pol = prepared("probability", corr)
    walk = run_hunt(corr, pol, (1, 1), "walk")
    direct = run_hunt(corr, pol, (1, 1), "direct")
    assert [corr.nodes[n] for n in walk.path] == ["s", "a", "s", "c"] and walk.cost == 5.0
    assert [corr.nodes[n] for n in direct.path] == ["s", "b", "c"] and direct.cost == 7.0


def test_expected_cost_differs_between_walk_and_direct(corr):
    """probability on corridor; arrangements (ball, hat): (b,a) .45, (b,c) .45, (c,a) .05,
    (c,c) .05.

    direct: (b,a) s,b,a = 3; (b,c) s,b,a,c = 2 + 1 + 4 = 7; (c,a) s,b,c,a = 2 + 5 + 4 = 11;
    (c,c) s,b,c = 7. E = 1.35 + 3.15 + 0.55 + 0.35 = 5.4.
    walk: (b,a) s,a,b = 2; (c,a) s,a,b,a,s,c = 7; (c,c) s,a,s,c = 5;
    (b,c) s,a,s,c,s,a,b = 10. E = 0.9 + 0.35 + 0.25 + 4.5 = 6.0.
    """
    assert expected_by_enumeration(corr, "probability", "direct") == pytest.approx(5.4)
    assert expected_by_enumeration(corr, "probability", "walk") == pytest.approx(6.0)


def test_walk_and_direct_agree_when_nothing_lies_on_the_way(corr):
    """proximity on corridor only moves to neighbours or past seen nodes: E = 4.75 for both.

    (b,a) .45: s,a,b = 2; (c,a) .05: s,a,b,c = 7; (b,c) .45: 7; (c,c) .05: 7.
    """
    for movement in ("direct", "walk"):
        assert expected_by_enumeration(corr, "proximity", movement) == pytest.approx(4.75)


def test_found_at_sees_multi_node_placements():
    """A lamp visible from {a, b}: found at a and at b, not at s."""
    inst = Instance.from_matrix(
        [[0, 1, 1], [1, 0, 1], [1, 1, 0]],
        {"lamp": {("a", "b"): 1.0}, "pen": {"b": 1.0}}, nodes=["s", "a", "b"], start="s",
    )
    assert [found_at(inst, (0, 0), n) for n in range(3)] == [0b00, 0b01, 0b11]


def test_step_follows_the_map_only_when_walking(corr):
    """From s to b: walk moves to a (next hop), direct jumps to b."""
    assert step(corr, "walk", 0, 2) == 1
    assert step(corr, "direct", 0, 2) == 2


GRAPHS = st.integers(1, 9).flatmap(lambda n: st.tuples(
    st.just(n),
    st.dictionaries(st.tuples(st.integers(0, n - 1), st.integers(0, n - 1)),
                    st.sampled_from([0.0, 1.0, 2.0, 2.5]), max_size=3 * n),
))


def _incomplete_map(graph) -> Instance:
    n, costs = graph
    edges = {(min(a, b), max(a, b)): c for (a, b), c in costs.items() if a != b}
    return Instance.from_edges([(str(a), str(b), c) for (a, b), c in edges.items()],
                               {"m": {"0": 1.0}}, start="0", nodes=[str(i) for i in range(n)])


@settings(max_examples=60, deadline=None)
@given(GRAPHS)
def test_closure_equals_floyd_warshall_and_routes_cost_what_it_says(graph):
    """Random incomplete maps with zero-cost edges: the closure is a plain Floyd-Warshall on
    the edges (a path of zero edges costs exactly 0), and each route's edges add up to it."""
    inst = _incomplete_map(graph)
    n = inst.n_nodes
    want = np.array(inst.direct)
    for k in range(n):
        want = np.minimum(want, want[:, [k]] + want[[k], :])
    assert np.array_equal(inst.cost, want)
    for a in range(n):
        for b in range(n):
            if np.isfinite(want[a, b]):
                r = inst.route(a, b)
                assert sum(inst.direct[x, y] for x, y in zip(r, r[1:], strict=False)) == want[a, b]


def test_a_path_of_zero_cost_edges_costs_zero():
    """s -0- a -0- b: e(s, b) is 0 exactly (it was 2 x the smallest float), so prob-prox
    scores b as a node at zero cost."""
    inst = Instance.from_edges([("s", "a", 0.0), ("a", "b", 0.0), ("b", "c", 1.0)],
                               {"m": {"a": 0.5, "c": 0.5}}, start="s")
    assert inst.cost[0].tolist() == [0.0, 0.0, 0.0, 1.0]
    assert inst.route(0, 2) == [0, 1, 2]


@settings(max_examples=60, deadline=None)
@given(GRAPHS)
def test_next_hop_is_the_second_node_of_route(graph):
    """On random incomplete maps (zero costs, ties, unreachable nodes) next_hop[a, b] is
    route(a, b)[1], next_hop[a, a] = a, and -1 where b cannot be reached."""
    inst = _incomplete_map(graph)
    n = inst.n_nodes
    want = np.full((n, n), -1)
    for a in range(n):
        for b in range(n):
            if np.isfinite(inst.cost[a, b]):
                want[a, b] = a if a == b else inst.route(a, b)[1]
    assert np.array_equal(inst.next_hop, want)


@pytest.mark.parametrize("movement", ["direct", "walk"])
def test_a_move_to_an_unreachable_node_is_refused(movement):
    """z has no edge: choosing it is a PolicyError naming it (direct moved there at infinite
    cost, walk failed with 'negative shift count')."""

    class ToZ(Policy):
        name = "test-to-z"

        def choose(self, belief):
            return 2

    inst = Instance.from_edges([("s", "a", 1.0)], {"m": {"a": 1.0}}, start="s",
                               nodes=["s", "a", "z"])
    pol = ToZ()
    pol.prepare(inst)
    with pytest.raises(PolicyError, match="chose node 'z', which cannot be reached from 's'"):
        run_hunt(inst, pol, (0,), movement)


def test_unknown_movement_is_refused():
    """The message lists the known models."""
    with pytest.raises(ValueError, match="unknown movement 'fly'; expected one of direct, walk"):
        check_movement("fly")


@pytest.mark.parametrize(
    ("policy", "message"),
    [
        (Stay, "chose the current node 's'"),
        (OffMap, "chose 3, not a node index"),
        (Yes, "chose True, not a node index"),
        (PingPong, "loops"),
    ],
)
def test_bad_policies_are_stopped_with_a_clear_error(tiny_line, policy, message):
    """A move to the current node, an index off the map and a loop raise PolicyError."""
    pol = policy()
    pol.prepare(tiny_line)
    with pytest.raises(PolicyError, match=message):
        run_hunt(tiny_line, pol, (1,))


# ---------------------------------------------------------------------- the shared step
class SlowStart(Policy):
    """Nearest candidate; its first call after prepare sleeps (a compile, a lazy table)."""

    name = "test-slow-start"

    def prepare(self, instance, rng=None):
        super().prepare(instance, rng)
        self.calls_ = 0

    def choose(self, belief):
        self.calls_ += 1
        if self.calls_ == 1:
            time.sleep(0.4)
        cand = belief.candidates
        return int(cand[np.argmin(belief.instance.cost[belief.node, cand])])


def test_first_call_set_up_is_not_charged_to_the_decisions(lab):
    """The sleeping first call is the untimed warm-up: run_hunt, simulate and evaluate report
    decision times far below the 0.4 s sleep, and the warm-up is one extra call only.

    The bounds are below the sleep with room for a loaded machine (at load 9 the 50 hunts'
    decisions summed to 0.2 s): a charged warm-up would add at least 0.4 s.
    """
    pol = prepare_policy(SlowStart(), lab)
    rec = run_hunt(lab, pol, (0, 0, 0, 0))
    assert rec.decision_time_s < 0.3
    assert pol.calls_ == rec.visits + 1  # the warm-up, then one call per move
    rec2 = run_hunt(lab, pol, (1, 1, 1, 1))  # warm already: no second warm-up
    assert pol.calls_ == rec.visits + rec2.visits + 1
    df = sh_opt.simulate(lab, SlowStart(), n_hunts=50, seed=0)
    assert df.decision_time_s.sum() < 0.3
    ev = sh_opt.evaluate(lab, SlowStart())
    assert ev.decision_time_s < 0.01


def test_the_warm_up_is_redone_after_preparing_on_another_instance(lab, box):
    """prepare_policy resets it: the new instance's first decision is a warm-up again."""
    pol = prepare_policy(SlowStart(), lab)
    run_hunt(lab, pol, (0, 0, 0, 0))
    prepare_policy(pol, box)
    t0 = time.perf_counter()
    rec = run_hunt(box, pol, (2,))
    assert time.perf_counter() - t0 >= 0.4 and rec.decision_time_s < 0.1


def test_a_policy_prepared_for_another_instance_is_refused_naming_both(lab, box):
    """8.4: prepared on one instance, asked on another: PolicyError naming both instances."""
    pol = prepare_policy(get("prob-prox"), lab)
    with pytest.raises(PolicyError, match=r"prepared for instance 'lab' \(8 nodes, 4 objects"
                                          r"\), not for the instance 'box4' \(4 nodes"):
        run_hunt(box, pol, (0,))
    fresh = get("prob-prox")
    with pytest.raises(PolicyError, match="was not prepared: call prepare"):
        run_hunt(box, fresh, (0,))


def test_an_equal_copy_of_the_prepared_instance_is_accepted(lab):
    """Equal content is the same instance (a file read twice)."""
    pol = prepare_policy(get("prob-prox"), lab)
    copy = Instance.from_dict(lab.to_dict())
    assert copy is not lab and copy == lab
    assert run_hunt(copy, pol, (0, 0, 0, 0)).cost == run_hunt(lab, pol, (0, 0, 0, 0)).cost


def test_prepare_policy_gives_the_generator_and_accepts_the_old_signature(box):
    """The generator reaches prepare; a prepare(self, instance) still works, with a warning."""

    class Old(Policy):
        name = "test-old"

        def prepare(self, instance):
            super().prepare(instance)

        def choose(self, belief):
            return int(belief.candidates[0])

    class Keeps(Old):
        name = "test-keeps"

        def prepare(self, instance, rng=None):
            super().prepare(instance)
            self.rng_ = rng

    rng = np.random.default_rng(1)
    assert prepare_policy(Keeps(), box, rng).rng_ is rng
    with pytest.warns(DeprecationWarning, match=r"prepare\(self, instance, rng=None\)"):
        pol = prepare_policy(Old(), box, rng)
    assert run_hunt(box, pol, (0,)).visits >= 1


def test_policy_generators_depend_on_seed_and_name_only():
    """policy_rng: same (seed, name) same stream; another name or seed another one; the run's
    SeedSequence is not advanced (the arrangements stay those of the seed)."""
    ss = np.random.SeedSequence(5)
    a = policy_rng(ss, "mcts").random(3)
    assert ss.n_children_spawned == 0
    assert np.array_equal(a, policy_rng(5, "mcts").random(3))
    assert not np.array_equal(a, policy_rng(5, "rollout").random(3))
    assert not np.array_equal(a, policy_rng(6, "mcts").random(3))
    assert not np.array_equal(a, policy_rng(5, "mcts", replication=1).random(3))


def test_simulate_hands_each_policy_its_generator(box):
    """The generator a policy gets in simulate is policy_rng(seed, name)."""

    class Records(Policy):
        name = "test-records"

        def prepare(self, instance, rng=None):
            super().prepare(instance, rng)
            self.first_ = rng.random()

        def choose(self, belief):
            return int(belief.candidates[0])

    pol = Records()
    sh_opt.simulate(box, pol, n_hunts=3, seed=9)
    assert pol.first_ == policy_rng(9, "test-records").random()


def test_the_one_prior_sampler_equals_numpy_choice_and_serves_a_generator(lab):
    """Seeded: object k draws choice(m, p) from SeedSequence(seed).spawn(k)[k], bit for bit.
    With a Generator every object draws from it in turn (the RL environment's episodes)."""
    got = sample_arrangements(lab, 500, 3)
    kids = np.random.SeedSequence(3).spawn(lab.n_objects)
    for k, obj in enumerate(lab.objects):
        p = np.array([pl.prob for pl in obj.placements])
        want = np.random.default_rng(kids[k]).choice(len(p), size=500, p=p / p.sum())
        assert np.array_equal(got[:, k], want)
    g1, g2 = np.random.default_rng(4), np.random.default_rng(4)
    rows = [tuple(sample_arrangements(lab, 1, g1)[0]) for _ in range(20)]
    assert rows == [tuple(sample_arrangements(lab, 1, g2)[0]) for _ in range(20)]
    from sh_opt.rl.env import HuntEnv

    env = HuntEnv(lab)
    env.reset(seed=4)
    g3 = np.random.default_rng(4)
    assert env.sample_arrangement() != () and env.arrangement == tuple(
        sample_arrangements(lab, 1, g3)[0])


class Coin(Policy):
    """Random candidate from its own generator: not deterministic."""

    name = "test-coin"
    deterministic = False

    def prepare(self, instance, rng=None):
        super().prepare(instance, rng)
        self.rng_ = rng or np.random.default_rng(0)

    def choose(self, belief):
        return int(self.rng_.choice(belief.candidates))


def test_a_random_policy_may_pass_a_state_twice_under_walk(corr):
    """Under walk a random policy re-decides at every node and can come back through a state;
    that is no loop (a deterministic policy would repeat it forever)."""
    pol = prepare_policy(Coin(), corr, np.random.default_rng(0))
    for arr, _ in all_arrangements(corr):
        for _ in range(20):
            assert run_hunt(corr, pol, arr, "walk").cost > 0


def test_the_loop_guard_has_one_rule_for_every_caller(tiny_line):
    """A deterministic policy repeating a state loops in run_hunt, simulate and evaluate with
    the same message; a random one is stopped by the move limit."""
    pol = prepare_policy(PingPong(), tiny_line)
    msg = "policy 'test-ping-pong' loops: back at node"
    with pytest.raises(PolicyError, match=msg):
        run_hunt(tiny_line, pol, (1,))
    with pytest.raises(PolicyError, match=msg):
        sh_opt.simulate(tiny_line, PingPong(), arrangements=[(1,)])
    with pytest.raises(PolicyError, match=msg):
        sh_opt.evaluate(tiny_line, PingPong())

    class RandomPingPong(PingPong):
        deterministic = False

    guard = LoopGuard(tiny_line, RandomPingPong())
    limit = LoopGuard.move_limit(tiny_line)
    for _ in range(limit + 1):  # the start state, then `limit` moves
        guard.see((0, 1, 0), hunt=0)
    with pytest.raises(PolicyError, match=f"more than {limit} moves"):
        guard.see((0, 1, 0), hunt=0)
    guard.see((0, 1, 0), hunt=1)  # a new hunt starts afresh


def test_hunt_record_has_to_dict_and_a_short_repr(box):
    """Vocabulary: cost, path, visits, decision_time_s; the repr cuts long paths."""
    rec = HuntRecord(cost=3.5, path=tuple(range(12)), visits=11, decision_time_s=1e-4)
    assert rec.to_dict() == {"cost": 3.5, "path": list(range(12)), "visits": 11,
                             "decision_time_s": 1e-4}
    assert repr(rec) == ("HuntRecord(cost=3.5, visits=11, path=(0, 1, 2, 3, 4, 5, 6, ...), "
                         "decision_time_s=0.0001)")


def test_the_step_charges_closure_costs_and_moves_by_the_model(corr):
    """HuntStep.move: walk goes one hop (s -> a, cost 1), direct to the target (cost 2)."""
    assert HuntStep(corr, movement="walk").move(0, 2) == (1, 1.0)
    assert HuntStep(corr).move(0, 2) == (2, 2.0)
    with pytest.raises(PolicyError, match="this hunt step has no policy"):
        HuntStep(corr).decide(sh_opt.Belief.prior(corr))
