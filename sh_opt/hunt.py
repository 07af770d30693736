"""One hunt: the movement models, the prior sampler and the hunt step, written once.

Movement models (chosen per run, never by the policy):

``direct`` (default, the paper's text)
    the robot goes to the chosen node at shortest-path cost and observes only that node;
``walk`` (the paper's simulator and robot)
    it follows the shortest path edge by edge, observes every node it passes, stops as soon as
    the last object is found, and asks the policy again at every node.

Conventions: the hunt starts with a free observation of the start node (an object placed at
the start is found at cost 0); a move to the current node is an error.

The step
--------
:class:`HuntStep` is the one implementation of a hunt's step, used by :func:`run_hunt`, the
simulator (:mod:`sh_opt.simulate`), the exact evaluator (:mod:`sh_opt.exact.evaluate`), the
stepping session (:mod:`sh_opt.session`) and the RL environment (:mod:`sh_opt.rl.env`):

1. *decide*: check that the policy was prepared for this instance
   (:func:`check_prepared`), ask it for a target and time the call;
2. *move*: apply the movement model (:func:`step`) and charge the closure cost;
3. *observe*: the Bayes update, always through :meth:`sh_opt.belief.Belief.observe_mask`;
4. *detect loops*: :class:`LoopGuard` — a hunt whose state ``Belief.key`` repeats is a loop
   and raises :class:`~sh_opt.errors.PolicyError`.

Decision timing (``decision_time_s``)
-------------------------------------
Counts :meth:`Policy.choose` only, and never the one-off set-up of a policy's first call
(numba compiling its kernels, PyTorch's first forward pass, a lazily built table). The rule:
the first decision after a policy was prepared on an instance is preceded by an untimed
:meth:`Policy.warm_up` on the same belief (by default one ``choose`` whose answer is
discarded); every decision after that is timed. ``prepare`` itself is never timed. A
stochastic policy's warm-up draws from its generator like any decision, so results stay
reproducible per seed.

Seeds
-----
A run's seed ``s`` is a :class:`numpy.random.SeedSequence`. The prior sampler gives object
``k`` the stream ``SeedSequence(s).spawn(n_objects)[k]`` (:func:`sample_arrangements`); the
policy named ``P`` gets the generator of the child of ``SeedSequence(s)`` with spawn key
``(POLICY_STREAM, crc32(P), replication)`` (:func:`policy_rng`): independent of the
arrangements, of the other policies and of the order in which policies run.
"""

from __future__ import annotations

import inspect
import time
import warnings
import zlib
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np

from .belief import Belief
from .errors import PolicyError
from .instance import Instance
from .policies.base import Policy

__all__ = [
    "MOVEMENTS", "POLICY_STREAM", "HuntRecord", "HuntStep", "LoopGuard", "check_movement",
    "check_prepared", "check_target", "found_at", "found_masks", "policy_rng",
    "prepare_policy", "run_hunt", "sample_arrangements", "seed_sequence", "step",
]

MOVEMENTS = ("direct", "walk")

POLICY_STREAM = 0x706F6C69
"""First spawn-key word of the policies' generators (``b"poli"``; see :func:`policy_rng`)."""


def check_movement(movement: str) -> str:
    """Return ``movement`` if it is a known movement model, else raise ``ValueError``."""
    if movement not in MOVEMENTS:
        raise ValueError(f"unknown movement {movement!r}; expected one of {', '.join(MOVEMENTS)}")
    return movement


@dataclass(frozen=True, repr=False)
class HuntRecord:
    """What happened in one hunt.

    Attributes
    ----------
    cost
        Total travel cost until the last object was found.
    path
        Observed nodes in order, starting with the start node.
    visits
        Number of moves (nodes travelled to after the start).
    decision_time_s
        Wall time spent in the policy's decisions (see the module docstring).
    """

    cost: float
    path: tuple[int, ...]
    visits: int
    decision_time_s: float

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types, the names of ``formulations/vocabulary.md``."""
        return {"cost": float(self.cost), "path": [int(n) for n in self.path],
                "visits": int(self.visits), "decision_time_s": float(self.decision_time_s)}

    def __repr__(self) -> str:
        path = self.path if len(self.path) <= 8 else (*self.path[:7], "...")
        shown = "(" + ", ".join(str(n) for n in path) + ")"
        return (f"HuntRecord(cost={self.cost:.6g}, visits={self.visits}, path={shown}, "
                f"decision_time_s={self.decision_time_s:.3g})")


# ---------------------------------------------------------------------- arrangements
def found_masks(instance: Instance, arrangement: Sequence[int]) -> dict[int, int]:
    """``{node: bitmask of the objects visible there}`` under ``arrangement`` (nodes where no
    object is visible are left out)."""
    masks: dict[int, int] = {}
    for k, (obj, j) in enumerate(zip(instance.objects, arrangement, strict=True)):
        for n in obj.placements[j].nodes:
            masks[n] = masks.get(n, 0) | (1 << k)
    return masks


def found_at(instance: Instance, arrangement: Sequence[int], node: int) -> int:
    """Bitmask of the objects visible from ``node`` under ``arrangement``."""
    return found_masks(instance, arrangement).get(node, 0)


def seed_sequence(seed: int | np.random.SeedSequence | None) -> np.random.SeedSequence:
    """The run's :class:`~numpy.random.SeedSequence` (``ValueError`` for a bad seed)."""
    if isinstance(seed, np.random.SeedSequence):
        return seed
    if isinstance(seed, bool):
        raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}")
    try:
        return np.random.SeedSequence(seed)
    except (TypeError, ValueError):
        raise ValueError(f"seed must be a non-negative integer or None, got {seed!r}") from None


def _cdfs(instance: Instance) -> list[np.ndarray]:
    """Per object, the normalised cumulative prior of its placements (as ``Generator.choice``
    builds it, so draws equal ``choice(m, p=p)`` bit for bit)."""
    out = []
    for obj in instance.objects:
        p = np.array([pl.prob for pl in obj.placements], dtype=float)
        cdf = (p / p.sum()).cumsum()
        cdf /= cdf[-1]
        out.append(cdf)
    return out


def sample_arrangements(
    instance: Instance,
    n_hunts: int,
    seed: int | np.random.SeedSequence | np.random.Generator | None,
) -> np.ndarray:
    """Sample ``n_hunts`` arrangements from the prior: the one prior sampler of sh_opt.

    Parameters
    ----------
    instance
        The instance.
    n_hunts
        Number of arrangements.
    seed
        An integer, a ``SeedSequence`` or ``None``: object ``k`` draws its placement indices
        from its own stream ``SeedSequence(seed).spawn(n_objects)[k]``, so the same seed always
        gives the same arrangements and every policy of a run meets them (common random
        numbers). A ``Generator`` (the RL environment's): every object draws from it, in
        object order.

    Returns
    -------
    numpy.ndarray
        ``(n_hunts, n_objects)`` int64 array; row ``h`` is the index of each object's placement.

    Raises
    ------
    ValueError
        If ``n_hunts`` is not a positive integer.
    sh_opt.limits.LimitError
        If the array would not fit in the memory budget (:data:`sh_opt.defaults.MAX_MEMORY`).
    """
    if isinstance(n_hunts, bool) or not isinstance(n_hunts, (int, np.integer)) or n_hunts < 1:
        raise ValueError(f"n_hunts must be a positive integer, got {n_hunts!r}")
    from .limits import check_hunts

    check_hunts(int(n_hunts), 8 * max(instance.n_objects, 1))
    if isinstance(seed, np.random.Generator):
        gens = [seed] * instance.n_objects
    else:
        gens = [np.random.default_rng(c)
                for c in seed_sequence(seed).spawn(instance.n_objects)]
    out = np.empty((int(n_hunts), instance.n_objects), dtype=np.int64)
    for k, (cdf, gen) in enumerate(zip(_cdfs(instance), gens, strict=True)):
        out[:, k] = np.minimum(cdf.searchsorted(gen.random(int(n_hunts)), side="right"),
                               len(cdf) - 1)
    return out


def policy_rng(
    seed: int | np.random.SeedSequence | None, name: str, replication: int = 0
) -> np.random.Generator:
    """The generator a run with ``seed`` gives the policy ``name`` (see the module docstring).

    The child of the run's ``SeedSequence`` with spawn key
    ``(*spawn_key, POLICY_STREAM, crc32(name), replication)``: what ``spawn`` would give at
    that key, without advancing the run's sequence.

    >>> a = policy_rng(7, "mcts").random()
    >>> a == policy_rng(7, "mcts").random() != policy_rng(7, "rollout").random()
    True
    """
    ss = seed_sequence(seed)
    key = (*ss.spawn_key, POLICY_STREAM, zlib.crc32(name.encode("utf-8")), int(replication))
    return np.random.default_rng(np.random.SeedSequence(ss.entropy, spawn_key=key))


# ---------------------------------------------------------------------- policies
def _describe(instance: Instance) -> str:
    name = f"{instance.name!r}" if instance.name else "(unnamed)"
    return f"{name} ({instance.n_nodes} nodes, {instance.n_objects} objects)"


def check_prepared(policy: Policy, instance: Instance) -> None:
    """Refuse a decision on ``instance`` by a policy prepared for another one.

    The one place of this check (:class:`HuntStep` calls it before every decision). An
    instance equal by content to the prepared one is accepted.

    Raises
    ------
    PolicyError
        Naming both instances (or saying the policy was never prepared).
    """
    got = getattr(policy, "instance_", None)
    if got is instance:
        return
    if got is None:
        raise PolicyError(
            f"policy {policy.name!r} was not prepared: call prepare(instance) first (a policy "
            "that overrides prepare must call super().prepare(instance, rng))"
        )
    if got != instance:
        raise PolicyError(
            f"policy {policy.name!r} was prepared for instance {_describe(got)}, not for the "
            f"instance {_describe(instance)} it is asked about; prepare it again, or use one "
            "policy object per instance"
        )


_TAKES_RNG: dict[type, bool] = {}


def prepare_policy(
    policy: Policy, instance: Instance, rng: np.random.Generator | None = None
) -> Policy:
    """``policy.prepare(instance, rng)``, the way every runner of sh_opt prepares a policy.

    The next decision is then preceded by a warm-up (see the module docstring). A policy
    written before ``prepare`` took a generator (``prepare(self, instance)``) is prepared
    without it, with a ``DeprecationWarning``.
    """
    cls = type(policy)
    takes = _TAKES_RNG.get(cls)
    if takes is None:
        params = inspect.signature(policy.prepare).parameters
        takes = _TAKES_RNG[cls] = "rng" in params or any(
            p.kind in (p.VAR_POSITIONAL, p.VAR_KEYWORD) for p in params.values())
    if takes:
        policy.prepare(instance, rng=rng)
    else:
        warnings.warn(f"{cls.__name__}.prepare(instance) takes no rng; write "
                      "prepare(self, instance, rng=None) (see Policy.prepare)",
                      DeprecationWarning, stacklevel=2)
        policy.prepare(instance)
    policy.warm_for_ = None
    return policy


def check_target(instance: Instance, policy: Policy, target: object) -> int:
    """``target`` as a node index, or :class:`PolicyError` if the policy chose no node."""
    if isinstance(target, bool) or not isinstance(target, (int, np.integer)) or not (
        0 <= target < instance.n_nodes
    ):
        raise PolicyError(f"policy {policy.name!r} chose {target!r}, not a node index")
    return int(target)


def step(instance: Instance, movement: str, node: int, target: int) -> int:
    """The node the robot moves to next when heading for ``target`` (the movement model)."""
    if target == node:
        raise PolicyError(f"policy chose the current node {instance.nodes[node]!r}")
    if not np.isfinite(instance.cost[node, target]):
        raise PolicyError(f"policy chose node {instance.nodes[target]!r}, which cannot be "
                          f"reached from {instance.nodes[node]!r}")
    if movement == "walk":
        return int(instance.next_hop[node, target])
    return target


# ---------------------------------------------------------------------- loops
class LoopGuard:
    """The one loop rule: a hunt of a deterministic policy whose state ``Belief.key`` repeats
    is a loop (the policy would repeat the cycle forever). A policy that is not deterministic
    may pass a state twice (under ``walk`` it re-decides at every node) and is stopped only
    after :meth:`move_limit` moves.

    Two ways to feed it, for the two shapes of hunt loop:

    - :meth:`see` for a hunt walked forwards (:func:`run_hunt`, the simulator). A move that
      adds a node to the visited set makes a state unlike every earlier one, so only states
      with the same visited set are kept; a caller may therefore skip the moves that grow the
      visited set (the simulator does: only a move onto a visited node can repeat a state).
      ``hunt`` tells one hunt from the next.
    - :meth:`enter` / :meth:`leave` for a depth-first recursion over the outcomes (the exact
      evaluator): the states on the current branch are one hunt's states so far.
    """

    __slots__ = ("policy", "instance", "_keys", "_visited", "_hunt", "_moves", "_limit")

    def __init__(self, instance: Instance, policy: Policy) -> None:
        self.instance = instance
        self.policy = policy
        self._keys: set[tuple[int, int, int]] = set()
        self._visited = -1
        self._hunt: object = None
        self._moves = 0
        self._limit = None if policy.deterministic else self.move_limit(instance)

    @staticmethod
    def move_limit(instance: Instance) -> int:
        """Moves after which a hunt of a policy that is not deterministic is stopped:
        ``100 n (n + 1)``, a hundred times the longest hunt without a repeated state."""
        return 100 * instance.n_nodes * (instance.n_nodes + 1)

    def error(self, key: tuple[int, int, int]) -> PolicyError:
        """The loop error (it names the policy and the node)."""
        return PolicyError(
            f"policy {self.policy.name!r} loops: back at node {self.instance.nodes[key[0]]!r} "
            "with nothing new observed"
        )

    def see(self, key: tuple[int, int, int], hunt: object = 0) -> None:
        """Record a state of hunt ``hunt``; raise :meth:`error` if that hunt met it before."""
        if self._limit is not None:
            self._moves = self._moves + 1 if hunt == self._hunt else 0
            self._hunt = hunt
            if self._moves > self._limit:
                raise PolicyError(
                    f"policy {self.policy.name!r} loops: more than {self._limit} moves "
                    f"without finishing (now at node {self.instance.nodes[key[0]]!r})"
                )
            return
        if hunt != self._hunt or key[1] != self._visited:
            self._hunt, self._visited = hunt, key[1]
            self._keys = {key}
            return
        if key in self._keys:
            raise self.error(key)
        self._keys.add(key)

    def enter(self, key: tuple[int, int, int]) -> None:
        """Enter a state of the current branch; raise :meth:`error` if it is on it already."""
        if key in self._keys:
            raise self.error(key)
        self._keys.add(key)

    def leave(self, key: tuple[int, int, int]) -> None:
        """Leave a state of the current branch."""
        self._keys.discard(key)


# ---------------------------------------------------------------------- the step
class HuntStep:
    """The hunt step of one policy on one instance under one movement model.

    Parameters
    ----------
    instance
        The instance.
    policy
        A prepared policy (:func:`prepare_policy`); ``None`` for a caller that chooses the
        moves itself (the RL environment).
    movement
        ``"direct"`` or ``"walk"``.
    """

    __slots__ = ("instance", "policy", "movement", "cost", "_same")

    def __init__(
        self, instance: Instance, policy: Policy | None = None, movement: str = "direct"
    ) -> None:
        self.instance = instance
        self.policy = policy
        self.movement = check_movement(movement)
        self.cost = instance.cost
        self._same: object = instance  # an instance known to equal `instance`

    def start(self, found_mask: int) -> Belief:
        """The belief after the free observation of the start node."""
        return Belief.prior(self.instance).observe_mask(self.instance.start, found_mask)

    def decide(self, belief: Belief) -> tuple[int, float]:
        """The policy's target for ``belief`` (checked) and the seconds the decision took.

        Raises
        ------
        PolicyError
            If the policy was prepared for another instance, or chose no node.
        """
        policy = self.policy
        if policy is None:
            raise PolicyError("this hunt step has no policy")
        prepared = getattr(policy, "instance_", None)
        if prepared is not self._same or belief.instance is not self.instance:
            check_prepared(policy, belief.instance)
            if belief.instance is self.instance:
                self._same = prepared
        if getattr(policy, "warm_for_", None) is not prepared:
            policy.warm_up(belief)  # first call after prepare: compile / set-up, not timed
            policy.warm_for_ = prepared
        t0 = time.perf_counter()
        target = policy.choose(belief)
        spent = time.perf_counter() - t0
        return check_target(self.instance, policy, target), spent

    def move(self, node: int, target: int) -> tuple[int, float]:
        """``(next node, travel cost)`` of heading from ``node`` for ``target``."""
        nxt = step(self.instance, self.movement, node, target)
        return nxt, float(self.cost[node, nxt])

    def decide_move(self, belief: Belief) -> tuple[int, float, float]:
        """:meth:`decide` then :meth:`move`: ``(next node, travel cost, decision seconds)``."""
        target, spent = self.decide(belief)
        nxt, cost = self.move(belief.node, target)
        return nxt, cost, spent

    @staticmethod
    def observe(belief: Belief, node: int, found_mask: int) -> Belief:
        """The Bayes update after looking at ``node`` and seeing the objects of ``found_mask``."""
        return belief.observe_mask(node, found_mask)


def run_hunt(
    instance: Instance,
    policy: Policy,
    arrangement: tuple[int, ...],
    movement: str = "direct",
) -> HuntRecord:
    """Run one hunt of a prepared policy against a known arrangement (the reference loop).

    Parameters
    ----------
    instance
        The instance; the policy must have been prepared on it (:func:`prepare_policy`).
    policy
        The policy. A clairvoyant policy is told the arrangement first.
    arrangement
        Index of each object's true placement.
    movement
        ``"direct"`` or ``"walk"``.

    Raises
    ------
    PolicyError
        If the policy was prepared for another instance, chooses no node or the current node,
        or loops.
    """
    hs = HuntStep(instance, policy, movement)
    if policy.clairvoyant:
        policy.reveal(arrangement)
    found = found_masks(instance, arrangement)
    belief = hs.start(found.get(instance.start, 0))
    guard = LoopGuard(instance, policy)
    guard.see(belief.key)
    cost = 0.0
    path = [instance.start]
    spent = 0.0
    while not belief.done:
        nxt, c, t = hs.decide_move(belief)
        spent += t
        cost += c
        belief = hs.observe(belief, nxt, found.get(nxt, 0))
        path.append(nxt)
        guard.see(belief.key)
    return HuntRecord(cost=cost, path=tuple(path), visits=len(path) - 1, decision_time_s=spent)
