"""Exact evaluation of a policy: its expected travel cost, with no sampling.

A deterministic policy and a movement model define a decision tree: in every belief state the
policy names a target, the robot makes one move (to the target under ``direct``, one hop
towards it under ``walk``), and each observation outcome at the new node leads to a child
state with its posterior probability (from :func:`sh_opt.belief.outcome_distribution`). The
remaining cost ``R(b)`` satisfies

.. math::

    E[R(b)] = c_b + \\sum_{(p, m)} p \\, E[R(b \\oplus m)], \\qquad
    \\mathrm{Var}[R(b)] = \\sum p \\, \\big(\\mathrm{Var}[R(b \\oplus m)]
        + (E[R(b \\oplus m)] - \\bar\\mu)^2\\big), \\quad \\bar\\mu = \\sum p \\, E[R(b \\oplus m)],

with ``R = 0`` once every object is found. States are memoised on
:attr:`~sh_opt.belief.Belief.key`, which determines the belief. A clairvoyant policy (the
offline-optimal bound) is evaluated by the exact expectation over all arrangements instead.
See ``formulations/exact_evaluation.md``.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

from ..belief import Belief, outcome_distribution
from ..errors import PolicyError, ShOptError
from ..hunt import check_movement, check_target, run_hunt, step
from ..instance import Instance
from ..policies.base import Policy, get

__all__ = ["Evaluation", "EnumerationTooLarge", "evaluate", "METHODS"]

METHODS = ("exact", "monte-carlo", "auto")

#: Default limits of the exact enumeration.
MAX_STATES = 1_000_000
MAX_ARRANGEMENTS = 200_000
#: The cost distribution is kept only while it has at most this many distinct values.
MAX_SUPPORT = 100_000


class EnumerationTooLarge(ShOptError, RuntimeError):
    """The exact enumeration would exceed its limit (belief states or arrangements)."""


@dataclass(frozen=True)
class Evaluation:
    """The expected cost of one policy on one instance.

    Attributes
    ----------
    instance
        Instance name.
    policy
        Policy name.
    movement
        ``"direct"`` or ``"walk"``.
    method
        ``"exact"`` or ``"monte-carlo"``.
    expected_cost
        Expected travel cost (exact, or the Monte-Carlo mean).
    std
        Standard deviation of the travel cost (exact, or the sample standard deviation).
    values, probabilities
        The whole cost distribution (exact method, while it has at most ``MAX_SUPPORT`` distinct
        values; values equal within a relative 1e-9 are merged), else ``None``.
    n_states
        Belief states expanded (exact, non-clairvoyant) or arrangements enumerated
        (exact, clairvoyant); ``None`` for Monte-Carlo.
    n_hunts
        Number of simulated hunts (Monte-Carlo), else ``None``.
    ci95_low, ci95_high
        95% confidence interval of the mean; both equal ``expected_cost`` for exact values.
    runtime_s
        Wall time of the evaluation.
    """

    instance: str
    policy: str
    movement: str
    method: str
    expected_cost: float
    std: float
    values: tuple[float, ...] | None
    probabilities: tuple[float, ...] | None
    n_states: int | None
    n_hunts: int | None
    ci95_low: float
    ci95_high: float
    runtime_s: float

    def __post_init__(self) -> None:
        if self.method not in ("exact", "monte-carlo"):
            raise ValueError(f"method {self.method!r} not understood")
        if self.runtime_s < 0:
            raise ValueError("runtime_s < 0 not understood")

    def to_dict(self) -> dict:
        """The JSON record of ``sh-opt evaluate --json`` (keys as for ``simulate``)."""
        return {
            "instance": self.instance,
            "policy": self.policy,
            "movement": self.movement,
            "method": self.method,
            "n_hunts": self.n_hunts,
            "expected_cost": self.expected_cost,
            "std": self.std,
            "ci95_low": self.ci95_low,
            "ci95_high": self.ci95_high,
            "n_states": self.n_states,
            "runtime_s": self.runtime_s,
            "distribution": (
                None
                if self.values is None
                else {"values": list(self.values), "probabilities": list(self.probabilities)}
            ),
        }


def evaluate(
    instance: Instance,
    policy: Policy | str,
    movement: str = "direct",
    *,
    method: str = "exact",
    max_states: int = MAX_STATES,
    max_arrangements: int = MAX_ARRANGEMENTS,
    n_hunts: int = 10_000,
    seed: int | None = 0,
    distribution: bool = True,
) -> Evaluation:
    """Expected travel cost of a policy on an instance.

    Parameters
    ----------
    instance
        The instance.
    policy
        A registry name or a policy object (it is prepared on ``instance`` here).
    movement
        ``"direct"`` (default) or ``"walk"``.
    method
        ``"exact"`` (default): the recursion over the belief states the policy reaches (or, for
        a clairvoyant policy, the expectation over every arrangement); ``"monte-carlo"``: the
        mean of ``n_hunts`` simulated hunts (:func:`sh_opt.simulate`); ``"auto"``: exact if it
        fits within the limits and the policy is deterministic, else Monte-Carlo.
    max_states
        Limit on the belief states of the exact recursion.
    max_arrangements
        Limit on the arrangements enumerated for a clairvoyant policy.
    n_hunts, seed
        Monte-Carlo settings.
    distribution
        Keep the whole cost distribution (exact method); ``False`` saves time and memory on
        large trees (``values`` and ``probabilities`` are then ``None``).

    Returns
    -------
    Evaluation

    Raises
    ------
    EnumerationTooLarge
        If ``method="exact"`` and the enumeration exceeds a limit (the message gives the counts),
        or a hunt takes more moves than the recursion can follow (about 500).
    PolicyError
        If the policy is not deterministic (exact method), or loops, or cannot finish.

    Examples
    --------
    >>> from sh_opt import Instance
    >>> inst = Instance.from_matrix([[0, 1, 2], [1, 0, 1], [2, 1, 0]],
    ...                             {"mug": {"1": 0.5, "2": 0.5}})
    >>> evaluate(inst, "proximity").expected_cost   # 1, then 1 more half of the time
    1.5
    """
    check_movement(movement)
    if method not in METHODS:
        raise ValueError(f"unknown method {method!r}; expected one of {', '.join(METHODS)}")
    pol = get(policy)
    if method == "monte-carlo":
        return _monte_carlo(instance, pol, movement, n_hunts, seed)
    try:
        return _exact(instance, pol, movement, max_states, max_arrangements, distribution)
    except EnumerationTooLarge:
        if method == "auto":
            return _monte_carlo(instance, pol, movement, n_hunts, seed)
        raise
    except PolicyError:
        if method == "auto" and not pol.deterministic:
            return _monte_carlo(instance, pol, movement, n_hunts, seed)
        raise


# ---------------------------------------------------------------------- exact
def _exact(
    instance: Instance, policy: Policy, movement: str, max_states: int, max_arrangements: int,
    distribution: bool,
) -> Evaluation:
    t0 = time.perf_counter()
    if policy.clairvoyant:
        moments, dist, n = _over_arrangements(instance, policy, movement, max_arrangements)
    else:
        if not policy.deterministic:
            raise PolicyError(
                f"policy {policy.name!r} is not deterministic: exact evaluation needs a policy "
                "whose choice is a function of the belief state; use method='monte-carlo'"
            )
        policy.prepare(instance)
        tree = _Tree(instance, policy, movement, max_states, distribution)
        prior = Belief.prior(instance)
        try:
            moments, dist = _mixture(
                0.0, [(p, tree.value(prior.observe_mask(instance.start, m)))
                      for p, m in outcome_distribution(prior, instance.start)]
            )
        except RecursionError:
            raise EnumerationTooLarge(
                f"exact evaluation of {policy.name!r} on {instance.name or 'the instance'!r}: "
                f"a hunt takes more moves than the recursion can follow (about "
                f"{sys.getrecursionlimit() // 2}); use method='monte-carlo'"
            ) from None
        n = len(tree.memo)
    mean, var = moments
    values, probs = _merge(dist) if dist is not None and distribution else (None, None)
    return Evaluation(
        instance=instance.name,
        policy=policy.name,
        movement=movement,
        method="exact",
        expected_cost=mean,
        std=math.sqrt(max(var, 0.0)),
        values=values,
        probabilities=probs,
        n_states=n,
        n_hunts=None,
        ci95_low=mean,
        ci95_high=mean,
        runtime_s=time.perf_counter() - t0,
    )


_Value = tuple[tuple[float, float], dict[float, float] | None]


def _mixture(cost: float, children: list[tuple[float, _Value]]) -> _Value:
    """Mean, variance (and distribution) of ``cost + R``, ``R`` the children's mixture.

    The variance by the law of total variance (no cancellation of large second moments).
    """
    m1 = sum(p * v[0][0] for p, v in children)
    var = sum(p * (v[0][1] + (v[0][0] - m1) ** 2) for p, v in children)
    dists = [v[1] for _, v in children]
    dist: dict[float, float] | None = None
    if all(d is not None for d in dists):
        dist = {}
        for (p, _), d in zip(children, dists, strict=True):
            for x, q in d.items():
                dist[cost + x] = dist.get(cost + x, 0.0) + p * q
        if len(dist) > MAX_SUPPORT:
            dist = None
    return (cost + m1, var), dist


_DONE: _Value = ((0.0, 0.0), {0.0: 1.0})
_DONE_NO_DIST: _Value = ((0.0, 0.0), None)


class _Tree:
    """Memoised recursion over the belief states a deterministic policy reaches."""

    def __init__(
        self, instance: Instance, policy: Policy, movement: str, max_states: int, dist: bool
    ) -> None:
        self.instance = instance
        self.policy = policy
        self.movement = movement
        self.max_states = max_states
        self.done = _DONE if dist else _DONE_NO_DIST
        self.memo: dict[tuple[int, int, int], _Value] = {}
        self.active: set[tuple[int, int, int]] = set()

    def value(self, belief: Belief) -> _Value:
        if belief.done:
            return self.done
        key = belief.key
        hit = self.memo.get(key)
        if hit is not None:
            return hit
        inst = self.instance
        if key in self.active:
            raise PolicyError(
                f"policy {self.policy.name!r} loops: back at node {inst.nodes[belief.node]!r} "
                "with nothing new observed"
            )
        if len(self.memo) >= self.max_states:
            raise EnumerationTooLarge(
                f"exact evaluation of {self.policy.name!r} on {inst.name or 'the instance'!r} "
                f"needs more than max_states={self.max_states} belief states "
                f"({inst.n_arrangements} arrangements, {inst.n_nodes} nodes); raise max_states "
                "or use method='monte-carlo'"
            )
        target = check_target(inst, self.policy, self.policy.choose(belief))
        nxt = step(inst, self.movement, belief.node, target)
        cost = float(inst.cost[belief.node, nxt])
        self.active.add(key)
        children = [(p, self.value(belief.observe_mask(nxt, m)))
                    for p, m in outcome_distribution(belief, nxt)]
        self.active.discard(key)
        out = _mixture(cost, children)
        self.memo[key] = out
        return out


def _over_arrangements(
    instance: Instance, policy: Policy, movement: str, max_arrangements: int
) -> tuple[tuple[float, float], dict[float, float] | None, int]:
    """Exact expectation of a clairvoyant policy's cost over all arrangements."""
    n = instance.n_arrangements
    if n > max_arrangements:
        raise EnumerationTooLarge(
            f"exact evaluation of {policy.name!r} on {instance.name or 'the instance'!r} needs "
            f"all {n} arrangements, more than max_arrangements={max_arrangements}; raise "
            "max_arrangements or use method='monte-carlo'"
        )
    policy.prepare(instance)
    weighted = [(p, run_hunt(instance, policy, arr, movement).cost)
                for arr, p in instance.all_arrangements()]
    mean = sum(p * c for p, c in weighted)
    var = sum(p * (c - mean) ** 2 for p, c in weighted)
    dist: dict[float, float] | None = {}
    for p, c in weighted:
        dist[c] = dist.get(c, 0.0) + p
    if len(dist) > MAX_SUPPORT:
        dist = None
    return (mean, var), dist, n


def _merge(dist: dict[float, float]) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Sorted values and probabilities, merging values equal within a relative 1e-9."""
    xs = sorted(dist)
    values: list[float] = []
    probs: list[float] = []
    for x in xs:
        if values and abs(x - values[-1]) <= 1e-9 * max(abs(x), abs(values[-1]), 1e-300):
            probs[-1] += dist[x]
        else:
            values.append(x)
            probs.append(dist[x])
    return tuple(values), tuple(probs)


# ---------------------------------------------------------------------- Monte-Carlo
def _monte_carlo(
    instance: Instance, policy: Policy, movement: str, n_hunts: int, seed: int | None
) -> Evaluation:
    """Mean of simulated hunts through :func:`sh_opt.simulate` (common random numbers)."""
    from ..simulate import simulate  # the Monte-Carlo simulator (imported lazily)
    from ..stats import mean_ci

    t0 = time.perf_counter()
    frame = simulate(instance, [policy], n_hunts=n_hunts, seed=seed, movement=movement)
    cost = frame["cost"].to_numpy(dtype=float)
    mean, std, _, low, high = mean_ci(cost)
    if len(cost) < 2:  # one hunt: no spread, no interval
        std, low, high = 0.0, -math.inf, math.inf
    return Evaluation(
        instance=instance.name,
        policy=policy.name,
        movement=movement,
        method="monte-carlo",
        expected_cost=mean,
        std=std,
        values=None,
        probabilities=None,
        n_states=None,
        n_hunts=len(cost),
        ci95_low=low,
        ci95_high=high,
        runtime_s=time.perf_counter() - t0,
    )
