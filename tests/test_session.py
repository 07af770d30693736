"""The stepping session a robot drives: observe, next_node, route_to on an incomplete map."""

from __future__ import annotations

import pytest
from conftest import all_arrangements, make_lab

import sh_opt
from sh_opt import ObservationError, run_hunt
from sh_opt.hunt import found_at
from sh_opt.policies import Policy, get


def test_first_answer_is_the_start_node(corr):
    """Before anything is observed the robot is told to look around at the start."""
    s = sh_opt.start(corr, "prob-prox")
    assert s.next_node() == "s"
    assert s.route_to("b") == ["s", "a", "b"]


def test_direct_session_names_the_target_and_route_expands_it(corr):
    """probability, direct: target b (p 0.9), reached along s, a, b; ball there (cost 2);
    then a (1 away, tie with c on p 0.5 broken by distance), hat there: travelled 3."""
    s = sh_opt.start(corr, "probability", movement="direct")
    s.observe("s", [])
    assert s.next_node() == "b"
    assert s.route_to("b") == ["s", "a", "b"]
    s.observe("b", ["ball"])
    assert s.travelled == 2.0
    assert s.next_node() == "a"
    assert s.route_to("a") == ["b", "a"]
    s.observe("a", ["hat"])
    assert s.done and s.next_node() is None
    assert s.travelled == 3.0
    assert [corr.nodes[n] for n in s.path] == ["s", "b", "a"]


def test_walk_session_answers_the_next_node_on_the_way(corr):
    """probability, walk: heading for b the answer is a; the hat is seen there, then b."""
    s = sh_opt.start(corr, "probability", movement="walk")
    s.observe("s", [])
    assert s.next_node() == "a"
    s.observe("a", ["hat"])
    assert s.next_node() == "b"
    s.observe("b", ["ball"])
    assert s.done
    assert s.travelled == 2.0


def test_walk_session_turns_back_when_the_belief_changes(corr):
    """Hat not at a: c is certain (p 1) and the walk turns back to s on its way to c."""
    s = sh_opt.start(corr, "probability", movement="walk")
    s.observe("s", [])
    s.observe("a", [])
    assert s.next_node() == "s"
    s.observe("s", [])
    assert s.next_node() == "c"


@pytest.mark.parametrize("movement", ["direct", "walk"])
@pytest.mark.parametrize("name", ["proximity", "probability", "prob-prox"])
def test_session_driven_by_a_simulated_robot_matches_run_hunt(corr, name, movement):
    """Feeding the session what an arrangement shows gives run_hunt's path and cost."""
    pol = get(name)
    pol.prepare(corr)
    for arr, _ in all_arrangements(corr):
        ref = run_hunt(corr, pol, arr, movement)
        s = sh_opt.start(corr, name, movement=movement)
        node = s.next_node()
        while node is not None:
            n = corr.node_index[node]
            seen = found_at(corr, arr, n)
            s.observe(node, [k for k in range(corr.n_objects) if seen >> k & 1])
            node = s.next_node()
        assert tuple(s.path) == ref.path
        assert s.travelled == pytest.approx(ref.cost, rel=1e-12)


def test_a_first_observation_away_from_the_start_counts_the_travel(corr):
    """A robot that drives to b before looking at s has travelled e(s, b) = 2."""
    s = sh_opt.start(corr, "probability")
    s.observe("b", ["ball"])
    assert s.travelled == 2.0
    assert s.route_to("s") == ["b", "a", "s"]


def test_session_refuses_an_observation_the_prior_rules_out(corr):
    """A ball reported at s (prior 0 there) is an ObservationError naming both."""
    s = sh_opt.start(corr, "proximity")
    with pytest.raises(ObservationError, match="'ball' reported at node 's'"):
        s.observe("s", ["ball"])


def test_session_refuses_unknown_nodes_and_objects(corr):
    """Unknown names in observe and route_to raise ObservationError."""
    s = sh_opt.start(corr, "proximity")
    with pytest.raises(ObservationError, match="unknown node 'attic'"):
        s.observe("attic", [])
    with pytest.raises(ObservationError, match="unknown object 'sock'"):
        s.observe("s", ["sock"])
    with pytest.raises(ObservationError, match="unknown node 'attic'"):
        s.route_to("attic")


def test_session_refuses_a_clairvoyant_policy(corr):
    """A policy that must be told the arrangement cannot drive a real hunt."""

    class Oracle(Policy):
        name = "test-oracle"
        clairvoyant = True

        def choose(self, belief):  # pragma: no cover - never called
            return 0

    with pytest.raises(ObservationError, match="needs the hidden arrangement"):
        sh_opt.start(corr, Oracle())


def test_session_rejects_an_unknown_movement(corr):
    """The movement model is checked when the session starts."""
    with pytest.raises(ValueError, match="unknown movement 'teleport'"):
        sh_opt.start(corr, "proximity", movement="teleport")


def test_observe_after_the_hunt_is_over_is_refused_and_travel_stops(corr):
    """8.7: once every object is found, another observation raises and travelled stays."""
    s = sh_opt.start(corr, "probability")
    s.observe("s", [])
    s.observe("b", ["ball"])
    s.observe("a", ["hat"])
    assert s.done and s.travelled == 3.0
    with pytest.raises(ObservationError, match="the hunt is over"):
        s.observe("c", [])
    assert s.travelled == 3.0 and len(s.path) == 3


def test_a_string_for_the_objects_is_refused_by_type(corr):
    """8.7: observe("a", "hat") meant ["hat"]; it read "unknown object 'h'" before."""
    s = sh_opt.start(corr, "probability")
    with pytest.raises(TypeError, match=r"got the string 'hat'; write \['hat'\]"):
        s.observe("a", "hat")
    with pytest.raises(TypeError, match="got int 3"):
        s.observe("a", 3)
    assert s.path == []  # nothing was recorded


def test_one_policy_object_shared_by_two_sessions_on_different_instances_is_refused(corr, box):
    """8.4: the salesman prepared last for box4 must not answer for the corridor (it answered
    a node of the other instance before)."""
    pol = get("salesman")
    a = sh_opt.start(corr, pol)
    b = sh_opt.start(box, pol)  # prepares the same object for box4
    a.observe("s", [])
    with pytest.raises(sh_opt.PolicyError, match="prepared for instance 'box4'.*'corridor'"):
        a.next_node()
    b.observe("s", [])
    assert b.next_node() in box.nodes


def test_a_seeded_session_hands_its_policy_the_seeded_generator(corr):
    """start(..., seed=s): prepare gets policy_rng(s, name)."""
    from sh_opt.hunt import policy_rng

    class Records(Policy):
        name = "test-records-rng"

        def prepare(self, instance, rng=None):
            super().prepare(instance, rng)
            self.first_ = rng.random()

        def choose(self, belief):
            return int(belief.candidates[0])

    pol = Records()
    sh_opt.start(corr, pol, seed=12)
    assert pol.first_ == policy_rng(12, "test-records-rng").random()


def test_a_saved_policy_path_goes_to_the_loader(corr, tmp_path, monkeypatch):
    """A pathlib.Path is a saved policy (OptimalPolicy.load): used as saved, not re-prepared;
    without a loader the message says so."""
    from pathlib import Path

    from sh_opt.policies.optimal import OptimalPolicy

    saved = get("optimal")
    saved.prepare(corr)
    if not hasattr(OptimalPolicy, "load"):
        with pytest.raises(sh_opt.ShOptError, match="cannot load a saved policy"):
            sh_opt.start(corr, Path(tmp_path / "p.json"))
        monkeypatch.setattr(OptimalPolicy, "load", staticmethod(lambda path: saved),
                            raising=False)
    else:
        monkeypatch.setattr(OptimalPolicy, "load", staticmethod(lambda path: saved))
    s = sh_opt.start(corr, Path(tmp_path / "p.json"))
    assert s.policy is saved
    s.observe("s", [])
    assert s.next_node() in corr.nodes


def test_a_policy_saved_by_sh_opt_solve_drives_a_session_with_the_optimal_value(tmp_path):
    """`sh-opt solve lab.json --save-policy p.npz`, then `start(inst, Path("p.npz"))`: the
    session's decisions are the solved policy's, so its exact value is the optimum."""
    from pathlib import Path

    from sh_opt.cli import main
    from sh_opt.policies.optimal import OptimalPolicy

    lab = tmp_path / "lab.json"
    sh_opt.write(make_lab(), lab)
    assert main(["solve", str(lab), "--save-policy", str(tmp_path / "p.npz"), "--json"]) == 0
    inst = sh_opt.read(lab)
    s = sh_opt.start(inst, Path(tmp_path / "p.npz"))
    assert isinstance(s.policy, OptimalPolicy)
    best = sh_opt.solve(inst)
    assert sh_opt.evaluate(inst, s.policy).expected_cost == pytest.approx(best.expected_cost)
    s.observe(inst.nodes[inst.start], [])
    assert s.next_node() in inst.nodes
