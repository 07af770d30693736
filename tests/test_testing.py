"""sh_opt.testing.check_policy: it passes a good policy and names the check a bad one fails."""

from __future__ import annotations

import numpy as np
import pytest

from sh_opt.policies import Policy, select
from sh_opt.testing import CHECKS, PolicyCheckError, check_instances, check_policy


class Nearest(Policy):
    """A correct policy: the nearest candidate."""

    name = "test-nearest"

    def choose(self, belief):
        cand = belief.candidates
        return select(cand, belief.instance.cost[belief.node, cand])


class Stays(Nearest):
    """Answers the current node once something was found."""

    name = "test-stays"

    def choose(self, belief):
        return belief.node if belief.found else super().choose(belief)


class NoSuper(Nearest):
    """Overrides prepare without calling the base class (the instance is never recorded)."""

    name = "test-no-super"

    def prepare(self, instance, rng=None):
        self.table_ = instance.cost.copy()


class GlobalRandom(Policy):
    """Random, but from numpy's global state instead of the generator it is given."""

    name = "test-global-random"
    deterministic = False

    def choose(self, belief):
        return int(np.random.choice(belief.candidates))  # noqa: NPY002 (the fault shown)


class SeededRandom(GlobalRandom):
    """Random from the generator prepare() receives: reproducible per seed."""

    name = "test-seeded-random"

    def prepare(self, instance, rng=None):
        super().prepare(instance, rng)
        self.rng_ = rng if rng is not None else np.random.default_rng(0)

    def choose(self, belief):
        return int(self.rng_.choice(belief.candidates))


class Moody(Nearest):
    """Declares itself deterministic but alternates between two answers from call to call."""

    name = "test-moody"

    def __init__(self):
        self.calls_ = 0

    def choose(self, belief):
        self.calls_ += 1
        cand = belief.candidates
        return int(cand[self.calls_ % 2]) if len(cand) > 1 else int(cand[0])


class Renamed(Nearest):
    """Stores its setting under another name: get_params does not round-trip."""

    name = "test-renamed"

    def __init__(self, radius=1.0):
        self.r = radius


def test_a_correct_policy_passes_every_check_as_class_and_object():
    """The example policy of the docs passes, given as a class or as an object."""
    check_policy(Nearest)
    check_policy(Nearest())
    check_policy(SeededRandom)


@pytest.mark.parametrize(
    ("policy", "check", "words", "checks"),
    [
        (Stays, "valid_moves", "current node", None),
        (NoSuper, "valid_moves", "super().prepare", None),
        (GlobalRandom, "seeded", "generator prepare() receives", None),
        # Moody also loops under walk (valid_moves); its own fault is belief_only
        (Moody, "belief_only", "decides from the belief only", ["params", "belief_only"]),
        (Renamed, "params", "get_params", None),
    ],
)
def test_a_bad_policy_fails_the_check_that_names_its_fault(policy, check, words, checks):
    """Each faulty policy raises PolicyCheckError (an AssertionError) naming check, policy."""
    with pytest.raises(PolicyCheckError) as info:
        check_policy(policy, checks=checks)
    err = info.value
    assert isinstance(err, AssertionError)
    assert (err.check, err.policy) == (check, policy.name)
    assert f"check {check!r}" in str(err) and repr(policy.name) in str(err)
    assert words in str(err)


def test_other_instance_check_catches_a_policy_that_skips_the_step():
    """The refusal lives in the hunt step: a runner that bypasses it is not a policy's fault,
    but a policy that records no instance is caught (it cannot even run a hunt)."""
    with pytest.raises(PolicyCheckError) as info:
        check_policy(NoSuper, checks=["other_instance", "valid_moves"])
    assert info.value.check in ("other_instance", "valid_moves")


def test_checks_can_be_chosen_and_unknown_names_are_refused():
    """checks= picks a subset; a misspelt name is a ValueError listing the known ones."""
    check_policy(Stays, checks=["params"])  # its fault is elsewhere
    with pytest.raises(ValueError, match="known: params"):
        check_policy(Nearest, checks=["parmas"])
    assert list(CHECKS)[0] == "params"


def test_check_policy_refuses_what_is_not_a_policy():
    """A number is no policy."""
    with pytest.raises(TypeError, match="takes a Policy"):
        check_policy(3)


def test_check_instances_differ_and_include_an_incomplete_map():
    """other_instance needs two different instances; walk needs a map that is not complete."""
    insts = check_instances()
    assert insts[0] != insts[-1]
    corr = next(i for i in insts if i.name == "check-corridor")
    s, a, b = (corr.node_index[n] for n in "sab")
    assert int(corr.next_hop[s, b]) == a  # walking s -> b passes a
