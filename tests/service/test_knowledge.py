"""The knowledge base's Dirichlet maths (sh_opt.service.knowledge): pure, no database."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from sh_opt import Instance
from sh_opt.service.knowledge import object_knowledge, posterior_instance

from ._svc import LAB

NODES = ["a", "b", "c"]


def test_posterior_mean_by_hand():
    """Prior {a .5, b .5}, strength 2, 3 finds at a: a (1 + 3) / 5 = .8, b 1 / 5, c 0."""
    k = object_knowledge("mug", NODES, [(["a"], 0.5), (["b"], 0.5)], {"a": 3}, 2.0)
    assert k.categories == (("a",), ("b",), ("c",))
    assert k.pseudo == pytest.approx((1.0, 1.0, 0.0))
    assert k.counts == (3.0, 0.0, 0.0)
    assert k.mean == pytest.approx((0.8, 0.2, 0.0))


def test_a_find_where_nobody_expected_it_counts():
    """One find at c (typed-in 0): a = b = c = 1/3."""
    k = object_knowledge("mug", NODES, [(["a"], 0.5), (["b"], 0.5)], {"c": 1}, 2.0)
    assert k.mean == pytest.approx((1 / 3, 1 / 3, 1 / 3))


def test_no_typed_in_prior_is_uniform_over_all_nodes():
    """Four nodes, strength 2: pseudo-counts .5 each; 2 finds at n1 give 2.5/4 = .625."""
    nodes = ["n0", "n1", "n2", "n3"]
    k = object_knowledge("chair", nodes, None, {}, 2.0)
    assert k.mean == pytest.approx((0.25,) * 4)
    k = object_knowledge("chair", nodes, None, {"n1": 2}, 2.0)
    assert k.pseudo == pytest.approx((0.5,) * 4)
    assert k.mean == pytest.approx((0.125, 0.625, 0.125, 0.125))


def test_a_find_seen_from_two_placements_is_split():
    """Placements {a, b} .5 and {b, c} .5: a find at b credits each .5; at a only the first.
    Strength 1 and finds b, a: means (.5 + .5 + 1) / 3 = 2/3 and (.5 + .5) / 3 = 1/3."""
    k = object_knowledge("mug", NODES, [(["a", "b"], 0.5), (["b", "c"], 0.5)],
                         {"b": 1, "a": 1}, 1.0)
    assert k.counts == pytest.approx((1.5, 0.5))
    assert k.mean == pytest.approx((2 / 3, 1 / 3))
    assert k.node_probabilities() == pytest.approx({"a": 2 / 3, "b": 1.0, "c": 1 / 3})


@pytest.mark.parametrize("strength,finds,msg", [
    (0.0, {}, "strength"), (-1.0, {}, "strength"), (2.0, {"z": 1}, "unknown node 'z'"),
    (2.0, {"a": -1}, "negative"),
])
def test_bad_arguments_are_refused(strength, finds, msg):
    with pytest.raises(ValueError, match=msg):
        object_knowledge("mug", NODES, None, finds, strength)


@settings(max_examples=60, deadline=None)
@given(p=st.lists(st.floats(0.01, 1), min_size=1, max_size=5),
       counts=st.lists(st.integers(0, 20), min_size=5, max_size=5),
       strength=st.floats(0.1, 50))
def test_mean_is_the_weighted_blend_of_prior_and_frequencies(p, counts, strength):
    """mean = w * prior + (1 - w) * empirical, w = s / (s + C); it sums to 1."""
    nodes = [f"n{i}" for i in range(5)]
    prior = np.array(p + [0.0] * (5 - len(p)))
    prior /= prior.sum()
    placements = [([nodes[i]], float(prior[i])) for i in range(len(p))]
    finds = {nodes[i]: counts[i] for i in range(5)}
    k = object_knowledge("o", nodes, placements, finds, strength)
    by_node = k.node_probabilities()
    total = sum(counts)
    w = strength / (strength + total)
    for i, v in enumerate(nodes):
        emp = counts[i] / total if total else 0.0
        assert by_node[v] == pytest.approx(w * prior[i] + (1 - w) * emp, abs=1e-12)
    assert math.fsum(k.mean) == pytest.approx(1.0, abs=1e-12)


def test_posterior_instance_validates_and_keeps_the_map():
    """The exported instance is an sh_opt.Instance: same nodes and costs, new priors, zero
    categories dropped, objects restricted and ordered as asked, extra objects uniform."""
    lab = Instance.from_dict(LAB)
    out = posterior_instance(lab, {"plant": {"gc_2": 1}}, 2.0, extra_objects=["chair"],
                             objects=["chair", "plant"])
    assert isinstance(out, Instance)
    assert out.nodes == lab.nodes and np.array_equal(out.direct, lab.direct)
    assert [o.name for o in out.objects] == ["chair", "plant"]
    plant = {out.nodes[p.nodes[0]]: p.prob for p in out.objects[1].placements}
    assert plant == pytest.approx({"whiteboard": 1.6 / 3, "gc_3": 0.2 / 3, "gc_2": 1.2 / 3})
    assert len(out.objects[0].placements) == lab.n_nodes
    assert out.metadata["knowledge"]["verified_finds"] == 1
    with pytest.raises(ValueError, match="unknown object 'nope'"):
        posterior_instance(lab, {}, 2.0, objects=["nope"])


def _tv(p: dict[str, float], q: dict[str, float]) -> float:
    keys = set(p) | set(q)
    return 0.5 * sum(abs(p.get(k, 0.0) - q.get(k, 0.0)) for k in keys)


def test_exported_prior_converges_to_the_true_distribution():
    """Simulated hunts drawn from a true distribution unlike the typed-in one.

    Truth: every lab object spread over nodes its typed-in prior gives zero or little mass.
    Each hunt draws the true arrangement, the robot finds every object where it is (one
    verified find per object), and the exported instance's distance to the truth is taken.

    Threshold: the exported mean is ``w * prior + (1 - w) * empirical`` with ``w = s / (s +
    C)``, so ``TV <= w * TV(prior, truth) + TV(empirical, truth) <= w + TV(empirical,
    truth)``. For K categories ``E TV(empirical) <= 0.5 * sum_k sqrt(p_k (1 - p_k) / C) <=
    0.5 * sqrt(K / C)``, and by McDiarmid (one hunt moves the empirical TV by at most 1/C)
    ``P(TV(empirical) > E + t) <= exp(-2 C t^2)``. With K = 8, C = 2000, s = 2: w = 0.001,
    E <= 0.0316; t = 0.045 gives a bound 0.078 exceeded with probability below 3e-4 per
    object. We check TV < 0.08 at C = 2000 for every object, and that it shrank from C = 20.
    """
    lab = Instance.from_dict(LAB)
    truth = {
        "plant": {"gc_0": 0.5, "gc_2": 0.3, "kitchen": 0.2},
        "bear": {"whiteboard": 0.1, "gc_1": 0.6, "fc": 0.3},
        "umbrella": {"gc_3": 0.7, "kitchen": 0.3},
        "ball": {"gc_middle": 0.25, "gc_0": 0.25, "gc_1": 0.25, "gc_2": 0.25},
    }
    rng = np.random.default_rng(20261212)
    finds: dict[str, dict[str, int]] = {o: {} for o in truth}
    tv_at: dict[int, dict[str, float]] = {}
    for hunt in range(1, 2001):
        for obj, dist in truth.items():
            where = list(dist)
            v = where[rng.choice(len(where), p=list(dist.values()))]
            finds[obj][v] = finds[obj].get(v, 0) + 1
        if hunt in (20, 200, 2000):
            inst = posterior_instance(lab, finds, 2.0)
            tv_at[hunt] = {
                o.name: _tv({inst.nodes[p.nodes[0]]: p.prob for p in o.placements},
                            truth[o.name])
                for o in inst.objects
            }
    for obj in truth:
        assert tv_at[2000][obj] < 0.08, (obj, tv_at)
        assert tv_at[2000][obj] < tv_at[20][obj], (obj, tv_at)
    # before any hunt the exported prior is the typed-in one, far from this truth
    start = posterior_instance(lab, {}, 2.0)
    assert min(_tv({start.nodes[p.nodes[0]]: p.prob for p in o.placements}, truth[o.name])
               for o in start.objects) > 0.3
