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
:attr:`~sh_opt.belief.Belief.key`, which determines the belief; every step goes through
:class:`sh_opt.hunt.HuntStep` and the loop check through :class:`sh_opt.hunt.LoopGuard`. A
clairvoyant policy (the offline-optimal bound) is evaluated by the exact expectation over all
arrangements instead. See ``formulations/exact_evaluation.md``.

Limits, checked before the work where they can be
-------------------------------------------------
``max_arrangements``
    a clairvoyant policy needs every arrangement: refused at once above it;
``max_states``
    before the recursion starts, a *pilot* of :data:`PILOT_HUNTS` sampled hunts (at most
    :data:`PILOT_SECONDS`, decisions reused by the recursion) estimates the number of belief
    states with the Chao2 estimator (a lower-bound estimator of the number of distinct states
    from how often the pilot met each); the enumeration is refused at once when the estimate,
    or the count of states met by the pilot, exceeds ``max_states``; the recursion also stops
    at ``max_states`` itself;
``max_memory``
    the recursion accounts its memory (states, distribution entries) and checks the process's
    resident memory every :data:`MEMORY_CHECK_EVERY` states: past the budget it drops the
    cost distribution (``values`` then ``None``) and, past it again, stops.

Every refusal is an :class:`EnumerationTooLarge` whose message names the settings (Python
keywords, or CLI flags on the command line, :mod:`sh_opt.limits`); ``method="auto"`` then
simulates instead. Costs so large that the variance would overflow are handled by an exact
power-of-two rescaling; an expected cost beyond the float range is refused, naming the
largest cost.
"""

from __future__ import annotations

import math
import sys
import time
from dataclasses import dataclass

import numpy as np

from ..belief import Belief, outcome_distribution
from ..defaults import MAX_ARRANGEMENTS, MAX_MEMORY, MAX_STATES, MAX_SUPPORT, N_HUNTS
from ..errors import PolicyError
from ..hunt import (
    HuntStep,
    LoopGuard,
    check_movement,
    found_masks,
    policy_rng,
    prepare_policy,
    run_hunt,
    sample_arrangements,
    seed_sequence,
)
from ..instance import Instance
from ..limits import LimitError, check_hunts, format_bytes, rss_bytes
from ..policies.base import Policy, resolve

__all__ = ["Evaluation", "EnumerationTooLarge", "ExactLimits", "StateEstimate", "evaluate",
           "estimate_states", "METHODS", "MAX_STATES", "MAX_ARRANGEMENTS", "MAX_SUPPORT"]

METHODS = ("exact", "monte-carlo", "auto")

#: Sampled hunts of the pilot that estimates the enumeration before it starts.
PILOT_HUNTS = 256
#: Wall-time cap of the pilot (it stops early, with fewer hunts, past it).
PILOT_SECONDS = 1.0
#: Bytes the recursion budgets per memoised state and per entry of a cost distribution
#: (measured with tracemalloc on the lab and paper-rule instances: ~330 and ~95).
STATE_BYTES = 400
DIST_ENTRY_BYTES = 120
#: States between two checks of the resident memory.
MEMORY_CHECK_EVERY = 4096


@dataclass(frozen=True)
class ExactLimits:
    """The limits of one exact evaluation (module docstring), checked when built.

    Attributes
    ----------
    max_states
        Belief states of the recursion.
    max_arrangements
        Arrangements of a clairvoyant policy's expectation.
    max_memory
        Memory budget of the recursion, in bytes.
    """

    max_states: int = MAX_STATES
    max_arrangements: int = MAX_ARRANGEMENTS
    max_memory: int = MAX_MEMORY

    def __post_init__(self) -> None:
        for name in ("max_states", "max_arrangements", "max_memory"):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < 1:
                raise ValueError(f"{name} must be a positive integer, got {v!r}")


class EnumerationTooLarge(LimitError, RuntimeError):
    """The exact enumeration would exceed a limit (belief states, arrangements or memory).

    ``str(e)`` names the Python keywords (``max_states=``), ``e.for_cli()`` the CLI flags.
    """


@dataclass(frozen=True, repr=False)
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
        values and fits the memory budget; values equal within a relative 1e-9 are merged),
        else ``None``.
    n_states
        Belief states expanded (exact, non-clairvoyant) or arrangements enumerated
        (exact, clairvoyant); ``None`` for Monte-Carlo.
    n_hunts
        Number of simulated hunts (Monte-Carlo), else ``None``.
    ci95_low, ci95_high
        95% confidence interval of the mean; both equal ``expected_cost`` for exact values.
    runtime_s
        Wall time of the evaluation (the policy's ``prepare`` included).
    decision_time_s
        Mean wall time of one decision of the policy (compile and first-call set-up
        excluded, see :mod:`sh_opt.hunt`): over the distinct states decided (exact), or over
        the hunts' decisions (Monte-Carlo). ``nan`` if the policy made no decision.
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
    decision_time_s: float = math.nan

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
            "decision_time_s": self.decision_time_s,
            "distribution": (
                None
                if self.values is None
                else {"values": list(self.values), "probabilities": list(self.probabilities)}
            ),
        }

    def __repr__(self) -> str:
        how = (f"n_states={self.n_states}" if self.method == "exact"
               else f"n_hunts={self.n_hunts}, ci95=({self.ci95_low:.6g}, {self.ci95_high:.6g})")
        return (f"Evaluation(policy={self.policy!r}, instance={self.instance!r}, "
                f"method={self.method!r}, expected_cost={self.expected_cost:.6g}, "
                f"std={self.std:.6g}, {how}, runtime_s={self.runtime_s:.3g})")


def evaluate(
    instance: Instance,
    policy: Policy | str,
    movement: str = "direct",
    *,
    method: str = "exact",
    max_states: int = MAX_STATES,
    max_arrangements: int = MAX_ARRANGEMENTS,
    max_memory: int | None = None,
    n_hunts: int = N_HUNTS,
    seed: int | None = 0,
    distribution: bool = True,
) -> Evaluation:
    """Expected travel cost of a policy on an instance.

    Parameters
    ----------
    instance
        The instance.
    policy
        A registry name, a policy object or class (it is prepared on ``instance`` here, with
        the generator :func:`sh_opt.hunt.policy_rng` gives ``seed`` and its name).
    movement
        ``"direct"`` (default) or ``"walk"``.
    method
        ``"exact"`` (default): the recursion over the belief states the policy reaches (or, for
        a clairvoyant policy, the expectation over every arrangement); ``"monte-carlo"``: the
        mean of ``n_hunts`` simulated hunts (:func:`sh_opt.simulate`); ``"auto"``: exact if it
        fits within the limits and the policy is deterministic, else Monte-Carlo.
    max_states
        Limit on the belief states of the exact recursion (see the module docstring).
    max_arrangements
        Limit on the arrangements enumerated for a clairvoyant policy.
    max_memory
        Memory budget of the exact recursion in bytes (default
        :data:`sh_opt.defaults.MAX_MEMORY`).
    n_hunts, seed
        Monte-Carlo settings; ``seed`` also seeds the policy's generator and the pilot.
    distribution
        Keep the whole cost distribution (exact method); ``False`` saves time and memory on
        large trees (``values`` and ``probabilities`` are then ``None``).

    Returns
    -------
    Evaluation

    Raises
    ------
    EnumerationTooLarge
        If ``method="exact"`` and the enumeration exceeds a limit, known before it starts or
        met on the way (the message gives the counts and names the settings), or a hunt takes
        more moves than the recursion can follow (about 500).
    PolicyError
        If the policy is not deterministic (exact method), or loops, or cannot finish.
    sh_opt.limits.LimitError
        If ``n_hunts`` hunts would not fit in memory (checked first), or the expected cost
        exceeds the float range.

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
    limits = ExactLimits(max_states, max_arrangements,
                         MAX_MEMORY if max_memory is None else max_memory)
    if isinstance(n_hunts, bool) or not isinstance(n_hunts, (int, np.integer)) or n_hunts < 1:
        raise ValueError(f"n_hunts must be a positive integer, got {n_hunts!r}")
    if method != "exact":
        from ..simulate import ROW_BYTES

        check_hunts(int(n_hunts), 8 * instance.n_objects + 300 + ROW_BYTES)
    pols = resolve(policy)
    if len(pols) != 1:
        raise ValueError(f"evaluate takes one policy, got {len(pols)}")
    pol = pols[0]
    ss = seed_sequence(seed)
    if method == "monte-carlo":
        return _monte_carlo(instance, pol, movement, n_hunts, ss)
    try:
        return _exact(instance, pol, movement, limits, distribution, ss)
    except EnumerationTooLarge:
        if method == "auto":
            return _monte_carlo(instance, pol, movement, n_hunts, ss)
        raise
    except PolicyError:
        if method == "auto" and not pol.deterministic:
            return _monte_carlo(instance, pol, movement, n_hunts, ss)
        raise


# ---------------------------------------------------------------------- exact
def _label(instance: Instance) -> str:
    return repr(instance.name or "the instance")


def _cost_scale(instance: Instance) -> float:
    """A power of two that brings the largest finite cost to about 1 when costs are huge
    (their squares, in the variance, would overflow), else 1. Exact: scaling by a power of
    two changes no rounding."""
    c = instance.cost
    top = float(c[np.isfinite(c)].max(initial=0.0))
    if top <= 2.0**400:
        return 1.0
    return 2.0 ** -math.frexp(top)[1]


def _exact(
    instance: Instance, policy: Policy, movement: str, limits: ExactLimits, distribution: bool,
    ss: np.random.SeedSequence,
) -> Evaluation:
    t0 = time.perf_counter()
    scale = _cost_scale(instance)
    decision_time = math.nan
    if policy.clairvoyant:
        moments, dist, n = _over_arrangements(instance, policy, movement,
                                              limits.max_arrangements, ss)
        dropped = False
    else:
        if not policy.deterministic:
            raise PolicyError(
                f"policy {policy.name!r} is not deterministic: exact evaluation needs a policy "
                "whose choice is a function of the belief state; use method='monte-carlo'"
            )
        prepare_policy(policy, instance, policy_rng(ss, policy.name))
        pilot = estimate_states(instance, policy, movement, seed=ss, prepared=True)
        max_states = limits.max_states
        if pilot.too_large(max_states):
            raise EnumerationTooLarge(
                f"exact evaluation of {policy.name!r} on {_label(instance)} needs more than "
                "{max_states} belief states: estimated before starting, from "
                f"{pilot.hunts} sampled hunts, at {max(pilot.chao2, pilot.met):,.0f} to "
                f"{max(pilot.knuth, pilot.met):.3g} ({instance.n_arrangements:,} "
                f"arrangements, {instance.n_nodes} nodes); raise " + "{max_states!} or use "
                "{method=monte-carlo}", max_states=max_states,
            )
        tree = _Tree(instance, policy, movement, limits, distribution, scale, pilot.decisions)
        prior = Belief.prior(instance)
        try:
            moments, dist = _mixture(
                0.0, [(p, tree.value(prior.observe_mask(instance.start, m)))
                      for p, m in outcome_distribution(prior, instance.start)]
            )
        except RecursionError:
            raise EnumerationTooLarge(
                f"exact evaluation of {policy.name!r} on {_label(instance)}: a hunt takes "
                "more moves than the recursion can follow (about "
                f"{sys.getrecursionlimit() // 2}); use " + "{method=monte-carlo}"
            ) from None
        n = len(tree.memo)
        dropped = tree.dropped
        times = [tree.decisions[k][2] for k in tree.memo if k in tree.decisions]
        decision_time = float(np.mean(times)) if times else math.nan
    mean, var = moments
    mean, std = mean / scale, math.sqrt(max(var, 0.0)) / scale
    _check_finite(instance, policy, mean)
    values, probs = (_merge(dist, scale) if dist is not None and distribution and not dropped
                     else (None, None))
    return Evaluation(
        instance=instance.name,
        policy=policy.name,
        movement=movement,
        method="exact",
        expected_cost=mean,
        std=std,
        values=values,
        probabilities=probs,
        n_states=n,
        n_hunts=None,
        ci95_low=mean,
        ci95_high=mean,
        runtime_s=time.perf_counter() - t0,
        decision_time_s=decision_time,
    )


def _check_finite(instance: Instance, policy: Policy, mean: float) -> None:
    if math.isfinite(mean):
        return
    c = np.where(np.isfinite(instance.cost), instance.cost, -np.inf)
    a, b = np.unravel_index(int(np.argmax(c)), c.shape)
    raise LimitError(
        f"the expected cost of {policy.name!r} on {_label(instance)} exceeds the float range "
        f"(largest travel cost: cost[{instance.nodes[a]!r}, {instance.nodes[b]!r}] = "
        f"{float(c[a, b]):.6g}); rescale the instance's costs"
    )


_Value = tuple[tuple[float, float], dict[float, float] | None]


def _mixture(cost: float, children: list[tuple[float, _Value]], dist_ok: bool = True) -> _Value:
    """Mean, variance (and distribution, unless ``dist_ok`` is false) of ``cost + R``, ``R``
    the children's mixture.

    The variance by the law of total variance (no cancellation of large second moments).
    """
    m1 = sum(p * v[0][0] for p, v in children)
    var = 0.0
    for p, v in children:
        d = v[0][0] - m1
        var += p * (v[0][1] + d * d)
    dists = [v[1] for _, v in children]
    dist: dict[float, float] | None = None
    if dist_ok and all(d is not None for d in dists):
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
        self, instance: Instance, policy: Policy, movement: str, limits: ExactLimits,
        dist: bool, scale: float, decisions: dict[tuple[int, int, int], tuple[int, float, float]],
    ) -> None:
        self.instance = instance
        self.policy = policy
        self.step = HuntStep(instance, policy, movement)
        self.guard = LoopGuard(instance, policy)
        self.max_states = limits.max_states
        self.done = _DONE if dist else _DONE_NO_DIST
        self.memo: dict[tuple[int, int, int], _Value] = {}
        self.decisions = decisions
        self.budget = limits.max_memory
        self.scale = scale
        self.dist_entries = 0
        self.dropped = False
        self.rss0 = rss_bytes()

    def value(self, belief: Belief) -> _Value:
        if belief.done:
            return self.done
        key = belief.key
        hit = self.memo.get(key)
        if hit is not None:
            return hit
        self.guard.enter(key)
        if len(self.memo) >= self.max_states:
            inst = self.instance
            raise EnumerationTooLarge(
                f"exact evaluation of {self.policy.name!r} on {_label(inst)} needs more than "
                "{max_states} belief states " + f"({inst.n_arrangements:,} arrangements, "
                f"{inst.n_nodes} nodes); raise " + "{max_states!} or use {method=monte-carlo}",
                max_states=self.max_states,
            )
        d = self.decisions.get(key)
        if d is None:
            d = self.decisions[key] = self.step.decide_move(belief)
        nxt, cost, _ = d
        observe = self.step.observe
        children = [(p, self.value(observe(belief, nxt, m)))
                    for p, m in outcome_distribution(belief, nxt)]
        self.guard.leave(key)
        out = _mixture(cost * self.scale, children, not self.dropped)
        self.memo[key] = out
        if out[1] is not None:
            self.dist_entries += len(out[1])
        if len(self.memo) % 256 == 0:
            self._check_memory()
        return out

    def used(self) -> int:
        """Bytes accounted to the memo (states and distribution entries)."""
        return (len(self.memo) + len(self.decisions)) * STATE_BYTES + \
            self.dist_entries * DIST_ENTRY_BYTES

    def _check_memory(self) -> None:
        used = self.used()
        if len(self.memo) % MEMORY_CHECK_EVERY == 0 and self.rss0 is not None:
            now = rss_bytes()
            if now is not None:
                used = max(used, now - self.rss0)
        if used <= self.budget:
            return
        if not self.dropped:  # first the distributions go (the moments stay exact)
            self.dropped = True
            self.done = _DONE_NO_DIST
            for k, (moments, _) in self.memo.items():
                self.memo[k] = (moments, None)
            self.dist_entries = 0
            if self.used() <= self.budget // 2:
                return
        inst = self.instance
        raise EnumerationTooLarge(
            f"exact evaluation of {self.policy.name!r} on {_label(inst)} stopped after "
            f"{len(self.memo):,} belief states: it needs more than the memory budget "
            "{max_memory}" + f" ({format_bytes(self.budget)}); raise {{max_memory!}} or "
            "use {method=monte-carlo}", max_memory=self.budget,
        )


# ---------------------------------------------------------------------- the pilot
@dataclass(frozen=True)
class StateEstimate:
    """What the pilot learnt before an exact evaluation (see :func:`estimate_states`).

    Attributes
    ----------
    hunts
        Sampled hunts run.
    met
        Distinct belief states they met (a certain lower bound on the enumeration).
    chao2
        Chao2 estimate of the number of states (a lower-bound estimator, ``>= met``).
    knuth
        Knuth's estimate of the size of the tree of histories (an upper-bound estimator: the
        recursion merges histories that reach the same state).
    decisions
        The decisions made, ``{key: (next node, travel cost, seconds)}`` (reused).
    """

    hunts: int
    met: int
    chao2: float
    knuth: float
    decisions: dict

    def too_large(self, max_states: int) -> bool:
        """Whether the enumeration is known to exceed ``max_states`` before it starts: the
        states met, or the lower estimate, exceed it, or the upper estimate exceeds it by
        :data:`KNUTH_MARGIN` (measured: Knuth's estimate is 1-3x the states on the paper-rule
        instances of 8-100 nodes)."""
        return (self.met > max_states or self.chao2 > max_states
                or self.knuth > KNUTH_MARGIN * max_states)


#: How far Knuth's estimate must exceed ``max_states`` to refuse on it alone.
KNUTH_MARGIN = 100.0


def estimate_states(
    instance: Instance,
    policy: Policy,
    movement: str = "direct",
    *,
    hunts: int = PILOT_HUNTS,
    seconds: float = PILOT_SECONDS,
    seed: int | np.random.SeedSequence | None = 0,
    prepared: bool = False,
) -> StateEstimate:
    """Estimate, from sampled hunts, how many belief states the exact recursion will expand.

    Each hunt of the pilot is a sampling unit and the states it meets are its incidences.

    - Chao2 (Chao 1987): with ``D`` states met, ``Q1`` of them by exactly one hunt, ``Q2`` by
      exactly two, and ``H`` hunts, ``D + (H - 1) / H * Q1 (Q1 - 1) / (2 (Q2 + 1))``; it
      estimates the distinct states from below.
    - Knuth (1975): the mean over the hunts of ``sum_t 1 / pi_t``, ``pi_t`` the probability of
      the hunt's observations up to its ``t``-th state (from
      :func:`sh_opt.belief.outcome_distribution`); unbiased for the number of histories,
      which is at least the number of states.

    Parameters
    ----------
    instance, policy, movement
        As for :func:`evaluate`; the policy must be deterministic and not clairvoyant.
    hunts, seconds
        At most ``hunts`` hunts, stopping early once ``seconds`` have passed (at least one).
    seed
        Seed of the pilot's arrangements (their own stream, spawn key ``b"pilo"``).
    prepared
        Whether the policy is prepared on ``instance`` already.
    """
    from ..simulate import Memo

    if not prepared:
        prepare_policy(policy, instance, policy_rng(seed, policy.name))
    ss = seed_sequence(seed)
    pilot_ss = np.random.SeedSequence(ss.entropy, spawn_key=(*ss.spawn_key, 0x70696C6F))
    arr = sample_arrangements(instance, hunts, pilot_ss)
    memo = Memo(instance, policy, movement)
    full = (1 << instance.n_objects) - 1
    prior = Belief.prior(instance)
    counts: dict[tuple[int, int, int], int] = {}
    deadline = time.perf_counter() + seconds
    done = 0
    histories = 0.0
    for h, row in enumerate(arr.tolist()):
        memo.hunt(found_masks(instance, row), h)
        belief, reach = prior, 1.0
        for node, fm in memo.last_path:
            reach *= dict((m, p) for p, m in outcome_distribution(belief, node)).get(fm, 0.0)
            belief = belief.observe_mask(node, fm)
            if belief.found != full and reach > 0:  # a finished state is not expanded
                counts[belief.key] = counts.get(belief.key, 0) + 1
                histories += 1.0 / reach
        done = h + 1
        if time.perf_counter() > deadline:
            break
    met = len(counts)
    q1 = sum(1 for c in counts.values() if c == 1)
    q2 = sum(1 for c in counts.values() if c == 2)
    chao2 = met + (done - 1) / done * q1 * (q1 - 1) / (2 * (q2 + 1))
    return StateEstimate(hunts=done, met=met, chao2=float(chao2), knuth=histories / done,
                         decisions=memo.decisions)


# ---------------------------------------------------------------------- clairvoyant
def _over_arrangements(
    instance: Instance, policy: Policy, movement: str, max_arrangements: int,
    ss: np.random.SeedSequence,
) -> tuple[tuple[float, float], dict[float, float] | None, int]:
    """Exact expectation of a clairvoyant policy's cost over all arrangements."""
    n = instance.n_arrangements
    if n > max_arrangements:
        raise EnumerationTooLarge(
            f"exact evaluation of {policy.name!r} on {_label(instance)} needs all {n:,} "
            "arrangements, more than {max_arrangements}; raise {max_arrangements!} or use "
            "{method=monte-carlo}", max_arrangements=max_arrangements,
        )
    prepare_policy(policy, instance, policy_rng(ss, policy.name))
    scale = _cost_scale(instance)
    weighted = [(p, run_hunt(instance, policy, arr, movement).cost * scale)
                for arr, p in instance.all_arrangements()]
    mean = sum(p * c for p, c in weighted)
    var = sum(p * (c - mean) * (c - mean) for p, c in weighted)
    dist: dict[float, float] | None = {}
    for p, c in weighted:
        dist[c] = dist.get(c, 0.0) + p
    if len(dist) > MAX_SUPPORT:
        dist = None
    return (mean, var), dist, n


def _merge(
    dist: dict[float, float], scale: float = 1.0
) -> tuple[tuple[float, ...], tuple[float, ...]]:
    """Sorted values (divided by ``scale``) and probabilities, merging values equal within a
    relative 1e-9."""
    xs = sorted(dist)
    values: list[float] = []
    probs: list[float] = []
    for x in xs:
        if values and abs(x - values[-1]) <= 1e-9 * max(abs(x), abs(values[-1]), 1e-300):
            probs[-1] += dist[x]
        else:
            values.append(x)
            probs.append(dist[x])
    return tuple(v / scale for v in values), tuple(probs)


# ---------------------------------------------------------------------- Monte-Carlo
def _monte_carlo(
    instance: Instance, policy: Policy, movement: str, n_hunts: int,
    ss: np.random.SeedSequence,
) -> Evaluation:
    """Mean of simulated hunts through :func:`sh_opt.simulate` (common random numbers)."""
    from ..simulate import simulate  # the Monte-Carlo simulator (imported lazily)
    from ..stats import mean_ci

    t0 = time.perf_counter()
    fresh = np.random.SeedSequence(ss.entropy, spawn_key=ss.spawn_key)  # spawn() leaves ss be
    frame = simulate(instance, [policy], n_hunts=n_hunts, seed=fresh, movement=movement)
    cost = frame["cost"].to_numpy(dtype=float)
    mean, std, _, low, high = mean_ci(cost)
    _check_finite(instance, policy, mean)
    if len(cost) < 2:  # one hunt: no spread, no interval
        std, low, high = 0.0, -math.inf, math.inf
    visits = int(frame["visits"].sum())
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
        decision_time_s=float(frame["decision_time_s"].sum()) / visits if visits else math.nan,
    )
