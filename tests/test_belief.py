"""The belief state: Bayes' rule by hand, p_any, candidates and observation errors."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sh_opt import Belief, Instance, ObservationError
from sh_opt.belief import outcome_distribution


def lamp_instance() -> Instance:
    """Multi-node placements: ``lamp`` visible from ``{a, b}`` (0.3) or ``{b, c}`` (0.7);
    ``pen`` at ``a`` (0.5) or ``c`` (0.5). Unit costs between every two of ``s, a, b, c``.
    """
    unit = [[0 if i == j else 1 for j in range(4)] for i in range(4)]
    return Instance.from_matrix(
        unit,
        {"lamp": {("a", "b"): 0.3, ("b", "c"): 0.7}, "pen": {"a": 0.5, "c": 0.5}},
        nodes=["s", "a", "b", "c"], start="s",
    )


def test_prior_p_any_combines_independent_objects(four):
    """p_any = 1 - prod(1 - p): a 0.2 (cup), b 1 - 0.2 * 0.5 = 0.9, c 0.5 (key), s 0."""
    b = Belief.prior(four)
    np.testing.assert_allclose(b.p_any, [0.0, 0.2, 0.9, 0.5])
    assert b.candidates.tolist() == [1, 2, 3]
    assert b.key == (0, 0, 0)
    assert not b.done


def test_empty_observation_renormalises_the_remaining_placements(four):
    """Nothing at ``a``: the cup is at ``b`` with probability 0.2 / 0.2 ... = 1; key unchanged."""
    b = Belief.prior(four).observe("a", [])
    np.testing.assert_allclose(b.posterior("cup"), [0.0, 1.0])
    np.testing.assert_allclose(b.posterior("key"), [0.5, 0.5])
    np.testing.assert_allclose(b.p_any, [0.0, 0.0, 1.0, 0.5])
    assert b.key == (1, 0b0010, 0)


def test_seeing_one_object_removes_it_and_rules_out_the_others_there(four):
    """At ``b`` the cup is seen and the key is not: the key must be at ``c``."""
    b = Belief.prior(four).observe("b", ["cup"])
    assert b.unfound == (1,)
    np.testing.assert_allclose(b.posterior("cup"), [0.0, 0.0])
    np.testing.assert_allclose(b.posterior("key"), [0.0, 1.0])
    np.testing.assert_allclose(b.node_prob, [[0, 0, 0, 0], [0, 0, 0, 1.0]])
    assert b.candidates.tolist() == [3]
    assert b.key == (2, 0b0100, 0b01)


def test_observe_returns_a_new_belief_and_leaves_the_old_one(four):
    """Beliefs are values: observing does not change the belief it starts from."""
    prior = Belief.prior(four)
    prior.observe("b", ["cup", "key"])
    np.testing.assert_allclose(prior.p_any, [0.0, 0.2, 0.9, 0.5])
    assert prior.found == 0


def test_finding_everything_makes_the_belief_done(four):
    """Both objects at ``b``: done, no candidate left, p_any 0 everywhere."""
    b = Belief.prior(four).observe("b", ["cup", "key"])
    assert b.done
    assert b.candidates.tolist() == []
    assert b.p_any.tolist() == [0.0, 0.0, 0.0, 0.0]


def test_multi_node_placement_is_seen_from_each_of_its_nodes():
    """lamp: a 0.3, b 0.3 + 0.7 = 1, c 0.7; p_any b = 1, a = 1 - 0.7 * 0.5 = 0.65."""
    b = Belief.prior(lamp_instance())
    np.testing.assert_allclose(b.node_prob[0], [0.0, 0.3, 1.0, 0.7])
    np.testing.assert_allclose(b.p_any, [0.0, 0.65, 1.0, 1 - 0.3 * 0.5])


def test_missing_a_multi_node_object_eliminates_every_placement_through_that_node():
    """Not seen at ``a``: ``{a, b}`` is out, so the lamp is at ``{b, c}``; pen at ``c``."""
    b = Belief.prior(lamp_instance()).observe("a", [])
    np.testing.assert_allclose(b.posterior("lamp"), [0.0, 1.0])
    np.testing.assert_allclose(b.posterior("pen"), [0.0, 1.0])
    np.testing.assert_allclose(b.p_any, [0.0, 0.0, 1.0, 1.0])


def test_multi_node_object_found_once_is_not_sought_again():
    """Lamp seen at ``a``: found; the pen (not seen at ``a``) is at ``c``; ``b`` is worthless."""
    b = Belief.prior(lamp_instance()).observe("a", ["lamp"])
    assert b.found == 0b01
    np.testing.assert_allclose(b.p_any, [0.0, 0.0, 0.0, 1.0])


def test_outcome_distribution_enumerates_every_subset(four):
    """At ``b``: cup 0.8 and key 0.5 independent -> 0.4, 0.4, 0.1, 0.1 for the four subsets."""
    out = dict((m, p) for p, m in outcome_distribution(Belief.prior(four), 2))
    assert set(out) == {0b00, 0b01, 0b10, 0b11}
    np.testing.assert_allclose([out[0b11], out[0b01], out[0b10], out[0b00]], [0.4, 0.4, 0.1, 0.1])


def test_outcome_probs_are_the_objects_marginals(four):
    """outcome_probs(b) = (cup 0.8, key 0.5); at ``s`` nothing can be seen."""
    b = Belief.prior(four)
    np.testing.assert_allclose(b.outcome_probs(2), [0.8, 0.5])
    np.testing.assert_allclose(b.outcome_probs(0), [0.0, 0.0])


def test_observe_mask_agrees_with_observe(four):
    """The trusted fast path gives the same posterior and key as the validated one."""
    slow = Belief.prior(four).observe("a", []).observe("c", ["key"])
    fast = Belief.prior(four).observe_mask(1, 0).observe_mask(3, 0b10)
    assert slow.key == fast.key
    np.testing.assert_allclose(slow.placement_posterior, fast.placement_posterior)
    np.testing.assert_allclose(slow.p_any, fast.p_any)


def test_nodes_and_objects_may_be_given_by_index(four):
    """``observe(2, [0])`` is ``observe("b", ["cup"])``."""
    assert Belief.prior(four).observe(2, [0]).key == Belief.prior(four).observe("b", ["cup"]).key


@pytest.mark.parametrize(
    ("node", "found", "message"),
    [
        ("zz", [], "unknown node 'zz'"),
        (99, [], "unknown node 99"),
        (-1, [], "unknown node -1"),
        (True, [], "unknown node True"),
        ("b", ["spoon"], "unknown object 'spoon'"),
        ("b", [5], "unknown object 5"),
        ("c", ["cup"], "object 'cup' reported at node 'c', where its posterior probability is 0"),
    ],
)
def test_impossible_observations_raise_a_clear_error(four, node, found, message):
    """Unknown names or indices and objects seen where their probability is 0 are refused."""
    with pytest.raises(ObservationError) as err:
        Belief.prior(four).observe(node, found)
    assert message in str(err.value)


def test_object_seen_where_the_posterior_has_ruled_it_out_is_refused(four):
    """Cup not at ``b`` means it is at ``a``; seeing it at ``b`` afterwards is impossible."""
    b = Belief.prior(four).observe("b", ["key"])
    with pytest.raises(ObservationError, match="'cup' reported at node 'b'"):
        b.observe("b", ["cup"])


def test_object_not_seen_where_it_must_be_is_refused(four):
    """After nothing at ``a`` the cup must be at ``b``; not reporting it there is an error."""
    b = Belief.prior(four).observe("a", [])
    with pytest.raises(ObservationError, match="'cup' not reported at node 'b', but it must be"):
        b.observe("b", ["key"])


def test_certain_object_must_be_reported():
    """An object with a single placement of probability 1 must be seen there."""
    inst = Instance.from_matrix([[0, 1], [1, 0]], {"mug": {"1": 1.0}})
    with pytest.raises(ObservationError, match="must be there"):
        Belief.prior(inst).observe("1", [])
    assert Belief.prior(inst).observe("1", ["mug"]).done


def test_found_object_seen_again_off_its_support_is_refused(four):
    """A found cup reported again at ``c`` (prior 0 there) is an error, at ``a`` it is not."""
    b = Belief.prior(four).observe("b", ["cup"])
    with pytest.raises(ObservationError, match="where its probability is 0"):
        b.observe("c", ["cup", "key"])
    assert b.observe("a", ["cup"]).found == 0b01


# ---------------------------------------------------------------------- brute force
def _brute_posterior(inst, observations):
    """Condition the joint prior on the observations by enumerating every arrangement."""
    import itertools

    post = [np.zeros(len(o.placements)) for o in inst.objects]
    p_any = np.zeros(inst.n_nodes)
    total = 0.0
    for combo in itertools.product(*(range(len(o.placements)) for o in inst.objects)):
        pls = [o.placements[j] for o, j in zip(inst.objects, combo, strict=True)]
        if any(
            {k for k, pl in enumerate(pls) if node in pl.nodes} != seen
            for node, seen in observations
        ):
            continue
        w = float(np.prod([pl.prob for pl in pls]))
        total += w
        found = set().union(*(s for _, s in observations))
        for k, j in enumerate(combo):
            if k not in found:
                post[k][j] += w
        for n in range(inst.n_nodes):
            if any(n in pl.nodes for k, pl in enumerate(pls) if k not in found):
                p_any[n] += w
    return [p / total for p in post], p_any / total


@settings(max_examples=40, deadline=None)
@given(
    n_nodes=st.integers(2, 6), n_objects=st.integers(1, 3), seed=st.integers(0, 10**6),
    steps=st.integers(0, 4), multi=st.booleans(),
)
def test_posterior_equals_conditioning_the_joint_prior_by_enumeration(
    n_nodes, n_objects, seed, steps, multi
):
    """Random paper-rule instances (or the multi-node lamp instance) and visit sequences:
    Belief's posterior and p_any equal the prior over all arrangements conditioned on what
    was (and was not) seen."""
    from sh_opt import generate
    from sh_opt.hunt import found_at

    if multi:
        inst = lamp_instance()
        n_nodes = inst.n_nodes
    else:
        inst = generate(n_nodes, n_objects, max_locations=min(3, n_nodes), seed=seed)
    rng = np.random.default_rng(seed)
    truth = tuple(int(rng.integers(len(o.placements))) for o in inst.objects)
    b = Belief.prior(inst)
    obs = []
    for node in [inst.start, *rng.integers(0, n_nodes, size=steps).tolist()]:
        mask = found_at(inst, truth, node)
        seen = {k for k in range(inst.n_objects) if mask >> k & 1}
        b = b.observe(node, sorted(seen))
        obs.append((node, seen))
    post, p_any = _brute_posterior(inst, obs)
    for k in range(inst.n_objects):
        np.testing.assert_allclose(b.posterior(k), post[k], atol=1e-12)
    np.testing.assert_allclose(b.p_any, p_any, atol=1e-12)
