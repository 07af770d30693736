"""The common policy checks, shipped: ``check_policy`` (as scikit-learn's ``check_estimator``).

Write a policy, check it, register it, run it::

    >>> import sh_opt
    >>> from sh_opt.policies import Policy, select
    >>> class Nearest(Policy):
    ...     name = "my-nearest"
    ...     def choose(self, belief):
    ...         cand = belief.candidates
    ...         return select(cand, belief.instance.cost[belief.node, cand])
    >>> sh_opt.testing.check_policy(Nearest)      # raises PolicyCheckError if a check fails

The checks (:data:`CHECKS`, in this order), each on small instances (:func:`check_instances`:
a complete 4-node map with two objects, an incomplete corridor where ``walk`` and ``direct``
differ, a one-object box, and a 7-node random instance), under both movement models:

``params``
    ``name`` is set; ``get_params()`` returns the ``__init__`` settings and
    ``type(p)(**p.get_params())`` rebuilds an equal policy; ``repr`` names the class.
``valid_moves``
    on every arrangement (at most 64 per instance) the hunt chooses node indices only, never
    the current node, finishes (no loop), sees every object, and costs the sum of its moves.
``seeded``
    two fresh copies prepared with the same seed give the same hunts (``simulate`` rows).
``belief_only`` (deterministic policies)
    the choice is a function of ``Belief.key``: equal keys met under different arrangements,
    and a belief rebuilt from scratch, give the same node.
``other_instance``
    a policy prepared on one instance refuses (``PolicyError``) to choose on another.
``simulate_evaluate``
    ``simulate`` equals the reference loop ``run_hunt`` hunt by hunt, and ``evaluate``
    (exact for a deterministic policy, Monte-Carlo otherwise) agrees with the enumeration.

A failed check raises :class:`PolicyCheckError`, an ``AssertionError`` whose message names the
check, the policy and where it failed (instance, movement, arrangement).
"""

from __future__ import annotations

import itertools
import math
from collections.abc import Callable, Iterable, Sequence
from typing import Any

import numpy as np

from .errors import PolicyError
from .hunt import (
    MOVEMENTS,
    found_masks,
    policy_rng,
    prepare_policy,
    run_hunt,
    sample_arrangements,
    step,
)
from .instance import Instance
from .policies.base import Policy

__all__ = ["CHECKS", "PolicyCheckError", "check_instances", "check_policy"]


class PolicyCheckError(AssertionError):
    """A common policy check failed.

    Attributes
    ----------
    check
        The check's name (one of :data:`CHECKS`).
    policy
        The policy's name.
    """

    def __init__(self, check: str, policy: str, message: str) -> None:
        self.check = check
        self.policy = policy
        super().__init__(f"check_policy({policy!r}): check {check!r} failed: {message}")


def check_instances() -> list[Instance]:
    """The small instances the checks run on (see the module docstring)."""
    from .generate import generate

    four = Instance.from_matrix(
        [[0, 1, 4, 3], [1, 0, 3, 3], [4, 3, 0, 2], [3, 3, 2, 0]],
        {"cup": {"a": 0.2, "b": 0.8}, "key": {"b": 0.5, "c": 0.5}},
        nodes=["s", "a", "b", "c"], start="s", name="check-two4",
    )
    corridor = Instance.from_edges(
        [("s", "a", 1.0), ("a", "b", 1.0), ("s", "c", 3.0)],
        {"ball": {"b": 0.9, "c": 0.1}, "hat": {"a": 0.5, "c": 0.5}},
        start="s", name="check-corridor",
    )
    box = Instance.from_matrix(
        [[0, 1, 2, 4], [1, 0, 2, 4], [2, 2, 0, 3], [4, 4, 3, 0]],
        {"box": {"a": 0.15, "b": 0.35, "c": 0.5}},
        nodes=["s", "a", "b", "c"], start="s", name="check-box4",
    )
    rand = generate(7, 3, seed=11).replace(name="check-random7")
    return [four, corridor, box, rand]


def _arrangements(instance: Instance, limit: int = 64) -> list[tuple[tuple[int, ...], float]]:
    """Every arrangement with its prior if at most ``limit``, else ``limit`` sampled ones
    weighted equally."""
    if instance.n_arrangements <= limit:
        return instance.all_arrangements()
    rows = sample_arrangements(instance, limit, 0).tolist()
    return [(tuple(r), 1.0 / limit) for r in rows]


def _fresh(policy: Policy) -> Policy:
    return type(policy)(**policy.get_params())


def _fail(check: str, policy: Policy, message: str) -> PolicyCheckError:
    return PolicyCheckError(check, policy.name or type(policy).__name__, message)


def _where(instance: Instance, movement: str, arrangement: Sequence[int] | None = None) -> str:
    text = f"on instance {instance.name!r} ({movement})"
    return text if arrangement is None else f"{text}, arrangement {tuple(arrangement)}"


# ---------------------------------------------------------------------- the checks
def check_params(policy: Policy, instances: Sequence[Instance], movements: Sequence[str]) -> None:
    """``name``, ``get_params`` round-trip and ``repr``."""
    if not isinstance(policy.name, str) or not policy.name:
        raise _fail("params", policy, f"{type(policy).__name__}.name must be a non-empty string")
    params = policy.get_params()
    if not isinstance(params, dict):
        raise _fail("params", policy, f"get_params() returned {type(params).__name__}, not dict")
    try:
        twin = type(policy)(**params)
    except Exception as exc:
        raise _fail("params", policy, f"type(p)(**p.get_params()) failed: {exc!r}; store the "
                    "__init__ settings unchanged as attributes of the same names") from exc
    if twin.get_params() != params:
        raise _fail("params", policy, f"rebuilt policy has get_params() {twin.get_params()!r}, "
                    f"not {params!r}")
    if type(policy).__name__ not in repr(policy):
        raise _fail("params", policy, f"repr {policy!r} does not name the class")


def _hunt(check: str, policy: Policy, instance: Instance, arr: tuple[int, ...], movement: str):
    try:
        return run_hunt(instance, policy, arr, movement)
    except PolicyError as exc:
        raise _fail(check, policy, f"{_where(instance, movement, arr)}: {exc}") from exc


def check_valid_moves(
    policy: Policy, instances: Sequence[Instance], movements: Sequence[str]
) -> None:
    """Valid node indices only, never the current node, every hunt finished."""
    for inst, movement in itertools.product(instances, movements):
        pol = prepare_policy(_fresh(policy), inst, policy_rng(0, policy.name))
        for arr, _ in _arrangements(inst):
            rec = _hunt("valid_moves", pol, inst, arr, movement)
            where = _where(inst, movement, arr)
            if rec.path[0] != inst.start or any(
                    not 0 <= n < inst.n_nodes for n in rec.path):
                raise _fail("valid_moves", pol, f"{where}: path {rec.path} leaves the map")
            if any(a == b for a, b in itertools.pairwise(rec.path)):
                raise _fail("valid_moves", pol, f"{where}: path {rec.path} stays on a node")
            masks = found_masks(inst, arr)
            seen = 0
            for n in rec.path:
                seen |= masks.get(n, 0)
            if seen != (1 << inst.n_objects) - 1:
                raise _fail("valid_moves", pol, f"{where}: the hunt ended with objects unseen")
            moves = math.fsum(float(inst.cost[a, b]) for a, b in itertools.pairwise(rec.path))
            if not math.isclose(rec.cost, moves, rel_tol=1e-12, abs_tol=1e-12):
                raise _fail("valid_moves", pol, f"{where}: cost {rec.cost} != moves {moves}")


def _rows(policy: Policy, instance: Instance, seed: int) -> np.ndarray:
    from .simulate import simulate

    df = simulate(instance, _fresh(policy), n_hunts=40, seed=seed)
    return df[["arrangement", "cost", "visits"]].to_numpy()


def check_seeded(policy: Policy, instances: Sequence[Instance], movements: Sequence[str]) -> None:
    """Same seed, same hunts (fresh copies of the policy)."""
    for inst in instances:
        try:
            a, b = _rows(policy, inst, 7), _rows(policy, inst, 7)
        except PolicyError as exc:
            raise _fail("seeded", policy, f"on instance {inst.name!r}: {exc}") from exc
        if not np.array_equal(a, b):
            raise _fail("seeded", policy, f"on instance {inst.name!r}: two runs with seed 7 "
                        "differ; draw randomness only from the generator prepare() receives")


def check_belief_only(
    policy: Policy, instances: Sequence[Instance], movements: Sequence[str]
) -> None:
    """A deterministic policy's choice depends on ``Belief.key`` only."""
    if not policy.deterministic:
        return
    from .belief import Belief

    for inst, movement in itertools.product(instances, movements):
        pol = prepare_policy(_fresh(policy), inst, policy_rng(0, policy.name))
        choices: dict[tuple[int, int, int], int] = {}
        for arr, _ in _arrangements(inst):
            if pol.clairvoyant:
                pol.reveal(arr)
                choices.clear()  # a clairvoyant policy may use what it was told
            masks = found_masks(inst, arr)
            belief = Belief.prior(inst).observe_mask(inst.start, masks.get(inst.start, 0))
            history = [(inst.start, masks.get(inst.start, 0))]
            for _ in range(inst.n_nodes * (inst.n_nodes + 1)):
                if belief.done:
                    break
                target = _choose("belief_only", pol, belief, inst, movement, arr)
                fresh = Belief.prior(inst)
                for n, m in history:
                    fresh = fresh.observe_mask(n, m)
                again = _choose("belief_only", pol, fresh, inst, movement, arr)
                before = choices.setdefault(belief.key, target)
                if target != again or target != before:
                    raise _fail("belief_only", pol, f"{_where(inst, movement, arr)}: at state "
                                f"{belief.key} it chose {before}, {target} and {again}; a "
                                "deterministic policy decides from the belief only")
                try:
                    nxt = step(inst, movement, belief.node, int(target))
                except PolicyError as exc:
                    raise _fail("belief_only", pol, f"{_where(inst, movement, arr)}: {exc}") \
                        from exc
                history.append((nxt, masks.get(nxt, 0)))
                belief = belief.observe_mask(nxt, masks.get(nxt, 0))


def _choose(check: str, pol: Policy, belief: Any, inst: Instance, movement: str, arr) -> int:
    try:
        return int(pol.choose(belief))
    except Exception as exc:
        raise _fail(check, pol, f"{_where(inst, movement, arr)}: choose raised {exc!r}") from exc


def check_other_instance(
    policy: Policy, instances: Sequence[Instance], movements: Sequence[str]
) -> None:
    """Prepared on one instance, refused on another (and again after preparing on that one)."""
    a, b = instances[0], instances[-1]
    pol = prepare_policy(_fresh(policy), a, policy_rng(0, policy.name))
    for prepared, asked in ((a, b), (b, a)):
        if prepared is b:
            prepare_policy(pol, b, policy_rng(0, policy.name))
        try:
            run_hunt(asked, pol, _arrangements(asked)[0][0])
        except PolicyError:
            continue
        raise _fail("other_instance", pol, f"prepared on {prepared.name!r}, it chose on "
                    f"{asked.name!r} without complaint; prepare() must call "
                    "super().prepare(instance, rng), which records the instance")


def check_simulate_evaluate(
    policy: Policy, instances: Sequence[Instance], movements: Sequence[str]
) -> None:
    """simulate == run_hunt hunt by hunt; evaluate == the enumeration."""
    from .exact.evaluate import evaluate
    from .simulate import simulate

    for inst, movement in itertools.product(instances, movements):
        arrs = _arrangements(inst)
        rows = [a for a, _ in arrs]
        try:
            df = simulate(inst, _fresh(policy), arrangements=rows, movement=movement, seed=3)
        except PolicyError as exc:
            raise _fail("simulate_evaluate", policy, f"{_where(inst, movement)}: simulate: "
                        f"{exc}") from exc
        pol = prepare_policy(_fresh(policy), inst, policy_rng(3, policy.name))
        ref = [_hunt("simulate_evaluate", pol, inst, a, movement).cost for a in rows]
        if policy.deterministic and not np.array_equal(df.cost.to_numpy(), np.array(ref)):
            raise _fail("simulate_evaluate", policy, f"{_where(inst, movement)}: simulate's "
                        f"costs {df.cost.tolist()} differ from run_hunt's {ref}")
        if inst.n_arrangements > len(arrs) or not policy.deterministic:
            continue  # the enumeration is a sample, or the policy's hunts are random
        expected = math.fsum(p * c for (_, p), c in zip(arrs, ref, strict=True))
        ev = evaluate(inst, _fresh(policy), movement, seed=3)
        if not math.isclose(ev.expected_cost, expected, rel_tol=1e-9, abs_tol=1e-9):
            raise _fail("simulate_evaluate", policy, f"{_where(inst, movement)}: evaluate "
                        f"gives {ev.expected_cost}, the enumeration {expected}")
    ev = evaluate(instances[0], _fresh(policy), method="monte-carlo", n_hunts=50, seed=3)
    if not math.isfinite(ev.expected_cost):
        raise _fail("simulate_evaluate", policy, "Monte-Carlo evaluate gave no finite cost")


CHECKS: dict[str, Callable[[Policy, Sequence[Instance], Sequence[str]], None]] = {
    "params": check_params,
    "valid_moves": check_valid_moves,
    "seeded": check_seeded,
    "belief_only": check_belief_only,
    "other_instance": check_other_instance,
    "simulate_evaluate": check_simulate_evaluate,
}
"""The checks :func:`check_policy` runs, by name, in order."""


def check_policy(
    policy_or_class: Policy | type[Policy],
    *,
    checks: Iterable[str] | None = None,
    instances: Sequence[Instance] | None = None,
    movements: Sequence[str] = MOVEMENTS,
) -> None:
    """Run the common checks on a policy (an object with its settings, or a class).

    Parameters
    ----------
    policy_or_class
        The policy to check; a class is instantiated with its default settings. It is not
        modified (every check works on copies rebuilt from ``get_params()``).
    checks
        Names of the checks to run (default: all of :data:`CHECKS`).
    instances
        Instances to run on (default: :func:`check_instances`). At least two, of different
        content, for ``other_instance``.
    movements
        Movement models to run under (default both).

    Raises
    ------
    PolicyCheckError
        The first check that fails (an ``AssertionError`` naming the check and the policy).
    PolicyError
        If the policy refuses the check instances in ``prepare`` (e.g. too many nodes).
    """
    policy = policy_or_class() if isinstance(policy_or_class, type) else policy_or_class
    if not isinstance(policy, Policy):
        raise TypeError(f"check_policy takes a Policy or a Policy subclass, got {policy!r}")
    names = list(CHECKS) if checks is None else list(checks)
    unknown = [n for n in names if n not in CHECKS]
    if unknown:
        raise ValueError(f"unknown checks {unknown}; known: {', '.join(CHECKS)}")
    insts = list(instances) if instances is not None else check_instances()
    for name in names:
        CHECKS[name](policy, insts, tuple(movements))
