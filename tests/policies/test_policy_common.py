"""Common checks run over EVERY registered policy (the list is read when the tests run, so a
policy registered later is covered without touching this file)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import all_arrangements, box4, corridor, make_lab, paper_rule, two_objects4

import sh_opt
from sh_opt import run_hunt
from sh_opt.hunt import found_at
from sh_opt.policies import Policy, available, get
from sh_opt.simulate import sample_arrangements

INSTANCES = {
    "two4": two_objects4,
    "box4": box4,
    "corridor": corridor,  # incomplete map: walk and direct differ
    "lab": make_lab,
    "paper-8": lambda: paper_rule(8, seed=5),
}
MOVEMENTS = ("direct", "walk")


def arrangements_of(inst, limit=80):
    """Every arrangement if there are at most ``limit``, else a sample of ``limit``."""
    if inst.n_arrangements <= limit:
        return [a for a, _ in all_arrangements(inst)]
    return [tuple(a) for a in sample_arrangements(inst, limit, 0).tolist()]


def prepared(name, inst):
    pol = get(name)
    pol.prepare(inst)
    return pol


@pytest.fixture(scope="module", params=list(INSTANCES))
def instance(request):
    return INSTANCES[request.param]()


@pytest.mark.parametrize("movement", MOVEMENTS)
@pytest.mark.parametrize("name", available())
def test_policy_finishes_every_hunt_through_valid_moves(name, movement, instance):
    """On every arrangement: only node indices, never the current node, every object's true
    placement touched by the path, and the cost is the sum of the moves' closure costs."""
    pol = prepared(name, instance)
    assert isinstance(pol, Policy) and pol.name == name
    for arr in arrangements_of(instance):
        rec = run_hunt(instance, pol, arr, movement)
        path = rec.path
        assert path[0] == instance.start
        assert all(0 <= n < instance.n_nodes for n in path)
        assert all(a != b for a, b in zip(path, path[1:], strict=False))
        seen = 0
        for n in path:
            seen |= found_at(instance, arr, n)
        assert seen == (1 << instance.n_objects) - 1
        moves = sum(instance.cost[a, b] for a, b in zip(path, path[1:], strict=False))
        assert rec.cost == pytest.approx(moves, rel=1e-12, abs=1e-12)
        assert rec.visits == len(path) - 1


@pytest.mark.parametrize("movement", MOVEMENTS)
@pytest.mark.parametrize("name", available())
def test_simulate_gives_the_reference_loop_results(name, movement, instance):
    """The simulator's memoised hunts equal run_hunt hunt by hunt (cost and visits)."""
    arrs = arrangements_of(instance)
    df = sh_opt.simulate(instance, name, arrangements=arrs, movement=movement)
    pol = prepared(name, instance)
    ref = [run_hunt(instance, pol, a, movement) for a in arrs]
    np.testing.assert_array_equal(df.cost.to_numpy(), [r.cost for r in ref])
    np.testing.assert_array_equal(df.visits.to_numpy(), [r.visits for r in ref])


@pytest.mark.parametrize("name", available())
def test_policy_is_deterministic_under_a_seed(name, instance):
    """Two runs with fresh policies and the same seed give the same rows."""
    a = sh_opt.simulate(instance, get(name), n_hunts=60, seed=42)
    b = sh_opt.simulate(instance, get(name), n_hunts=60, seed=42)
    np.testing.assert_array_equal(a.cost.to_numpy(), b.cost.to_numpy())
    np.testing.assert_array_equal(a.arrangement.to_numpy(), b.arrangement.to_numpy())


@pytest.mark.parametrize("name", available())
def test_no_policy_beats_the_clairvoyant_optimum(name, instance):
    """On each arrangement, cost >= the offline optimum (perfect information), if registered."""
    if "offline-optimal" not in available():
        pytest.skip("offline-optimal is not registered")
    arrs = arrangements_of(instance)
    mine = sh_opt.simulate(instance, name, arrangements=arrs).cost.to_numpy()
    best = sh_opt.simulate(instance, "offline-optimal", arrangements=arrs).cost.to_numpy()
    assert np.all(mine >= best - 1e-9 * np.maximum(1.0, best))


@pytest.mark.parametrize("name", available())
def test_policy_reports_its_settings(name):
    """get_params() and repr() work, and info() is a dict once prepared."""
    pol = get(name)
    assert isinstance(pol.get_params(), dict)
    assert type(pol).__name__ in repr(pol)
    pol.prepare(two_objects4())
    assert isinstance(pol.info(), dict)


# ---------------------------------------------------------------------- the shipped checks
@pytest.mark.parametrize("name", available())
def test_every_registered_policy_passes_check_policy(name):
    """sh_opt.testing.check_policy (valid moves, seeded, belief only, other instance refused,
    simulate/evaluate agree, get_params round-trip) passes for every policy in ``all``."""
    from sh_opt.testing import check_policy

    check_policy(get(name))


# ---------------------------------------------------------------------- the one resolver
def test_resolve_reads_all_names_objects_and_classes():
    """"all" expands in registry order, a name given twice counts once, objects stay the
    objects given, classes become default instances."""
    from sh_opt.policies import resolve, resolve_specs
    from sh_opt.policies.heuristics import ProbProx

    specs = resolve_specs(["prob-prox", "all"])
    assert specs == ["prob-prox", *[n for n in available() if n != "prob-prox"]]
    mine = get("proximity")
    pols = resolve([mine, ProbProx, "probability", "probability"])
    assert pols[0] is mine and isinstance(pols[1], ProbProx)
    assert [p.name for p in pols] == ["proximity", "prob-prox", "probability"]
    assert resolve_specs("all", include_reference=True) == available(include_reference=True)


@pytest.mark.parametrize(
    ("spec", "error", "message"),
    [
        ("nope", KeyError, "unknown policy 'nope'; known policies: proximity"),
        ([], ValueError, "no policy given"),
        ([3], TypeError, "a policy is a registry name, a Policy or a Policy class, got 3"),
    ],
)
def test_resolve_refuses_what_it_cannot_read(spec, error, message):
    """Unknown names list the known ones; an empty list and a number are refused."""
    from sh_opt.policies import resolve

    with pytest.raises(error, match=message):
        resolve(spec)


def test_resolve_refuses_two_different_policies_of_one_name():
    """Two objects, or an object and a name, of one name: which one was meant?"""
    from sh_opt.policies import resolve

    with pytest.raises(ValueError, match="policy 'proximity' is given twice"):
        resolve([get("proximity"), get("proximity")])
    with pytest.raises(ValueError, match="given twice"):
        resolve(["proximity", get("proximity")])
