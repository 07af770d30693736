"""The instance generator: the paper's rules, every parameter, byte-for-byte determinism."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import paper_rule
from scipy import stats

from sh_opt import generate
from sh_opt.formats.json_format import dumps


def test_same_seed_gives_the_same_file_byte_for_byte():
    """Two calls with the same arguments give identical JSON text; another seed does not."""
    a = dumps(generate(7, seed=11))
    assert a == dumps(generate(7, seed=11))
    assert a != dumps(generate(7, seed=12))


def test_generator_matches_an_independent_implementation_of_the_paper_rules():
    """conftest.paper_rule (plain numpy, written separately) draws the same instance."""
    for n, seed in [(3, 0), (5, 1), (8, 2), (10, 3)]:
        ours, ref = generate(n, seed=seed), paper_rule(n, seed=seed)
        assert np.array_equal(ours.coords, ref.coords)
        assert np.array_equal(ours.cost, ref.cost)
        for o, r in zip(ours.objects, ref.objects, strict=True):
            got = {ours.nodes[p.nodes[0]][1:]: p.prob for p in o.placements}
            assert got == {ref.nodes[p.nodes[0]]: p.prob for p in r.placements}


def test_metadata_records_every_parameter_and_rebuilds_the_instance():
    """metadata['generator'] holds the seed and parameters; generate(**params) repeats it."""
    inst = generate(6, 3, min_locations=2, max_locations=2, alpha=0.5, square=50.0, seed=9,
                    name="x", exclude_start=True)
    meta = inst.metadata["generator"]
    assert meta["seed"] == 9 and meta["version"] == 1
    assert meta["params"] == {"n_nodes": 6, "n_objects": 3, "min_locations": 2,
                              "max_locations": 2, "alpha": 0.5, "square": 50.0,
                              "exclude_start": True, "disjoint": False}
    assert generate(**meta["params"], seed=meta["seed"], name="x") == inst


def test_defaults_follow_the_paper():
    """4 objects, 1-3 distinct nodes each, start l0, complete Euclidean graph in a 100n square."""
    for seed in range(40):
        inst = generate(6, seed=seed)
        assert inst.n_objects == 4
        assert inst.nodes[inst.start] == "l0"
        assert inst.cost_kind == "euclidean"
        assert np.all((inst.coords >= 0) & (inst.coords < 600))
        diff = inst.coords[:, None, :] - inst.coords[None, :, :]
        assert np.allclose(inst.cost, np.hypot(diff[..., 0], diff[..., 1]))
        for o in inst.objects:
            nodes = [p.nodes for p in o.placements]
            assert 1 <= len(nodes) <= 3
            assert all(len(n) == 1 for n in nodes)
            assert len(set(nodes)) == len(nodes)
            assert abs(sum(p.prob for p in o.placements) - 1) < 1e-12
            assert all(p.prob > 0 for p in o.placements)


def test_location_count_is_uniform_and_probabilities_flat_dirichlet():
    """Over 3,000 objects the counts 1, 2, 3 are uniform (chi-square), and for two locations
    the first probability is uniform on (0, 1) (Kolmogorov-Smirnov), as a flat Dirichlet."""
    counts = np.zeros(3)
    firsts = []
    for seed in range(750):
        for o in generate(5, seed=seed).objects:
            counts[len(o.placements) - 1] += 1
            if len(o.placements) == 2:
                firsts.append(o.placements[0].prob)
    assert stats.chisquare(counts).pvalue > 1e-3
    assert stats.kstest(firsts, "uniform").pvalue > 1e-3


def test_disjoint_and_exclude_start_give_the_full_support():
    """6 objects x 3 locations at disjoint non-start nodes: a support of exactly 18 nodes."""
    inst = generate(19, 6, min_locations=3, max_locations=3, seed=1, exclude_start=True,
                    disjoint=True)
    assert len(inst.support) == 18
    assert inst.start not in inst.support
    assert inst.n_arrangements == 3**6


def test_square_and_name_are_honoured():
    """Coordinates lie in the given square; the default name encodes n, k and the seed."""
    inst = generate(5, square=1.0, seed=2)
    assert np.all(inst.coords < 1.0)
    assert inst.name == "gen-n5-k4-s2"
    assert generate(2, 1, 1, 1, name="mine").name == "mine"


def test_small_alpha_still_gives_positive_probabilities():
    """A concentration of 0.01 draws near-degenerate priors but no zero probability."""
    for seed in range(30):
        for o in generate(4, max_locations=3, alpha=0.01, seed=seed).objects:
            assert all(p.prob > 0 for p in o.placements)


@pytest.mark.parametrize(
    ("kwargs", "fragment"),
    [
        ({"n_nodes": 0}, "n_nodes must be at least 1, got 0"),
        ({"n_nodes": 2.5}, "n_nodes must be an integer, got 2.5"),
        ({"n_nodes": 5, "n_objects": 0}, "n_objects must be at least 1"),
        ({"n_nodes": 5, "min_locations": 3, "max_locations": 2},
         "min_locations (3) exceeds max_locations (2)"),
        ({"n_nodes": 2}, "max_locations=3 needs 3 distinct nodes, but only 2"),
        ({"n_nodes": 3, "exclude_start": True, "max_locations": 3},
         "only 2 can hold objects"),
        ({"n_nodes": 5, "disjoint": True}, "4 objects x max_locations=3 at disjoint nodes"),
        ({"n_nodes": 5, "alpha": 0}, "alpha must be positive and finite, got 0"),
        ({"n_nodes": 5, "alpha": float("nan")}, "alpha must be positive and finite"),
        ({"n_nodes": 5, "square": -1}, "square must be positive"),
        ({"n_nodes": 5, "seed": -1}, "seed must be at least 0, got -1"),
        ({"n_nodes": 5, "seed": True}, "seed must be an integer, got True"),
        ({"n_nodes": 5, "name": 3}, "name must be a string, got 3"),
    ],
)
def test_bad_parameters_are_rejected_with_their_value(kwargs, fragment):
    """Every parameter is validated; the message names it and the value."""
    with pytest.raises(ValueError) as err:
        generate(**kwargs)
    assert fragment in str(err.value)
