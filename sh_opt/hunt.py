"""Running one hunt: the movement models and the reference hunt loop.

Movement models (chosen per run, never by the policy):

``direct`` (default, the paper's text)
    the robot goes to the chosen node at shortest-path cost and observes only that node;
``walk`` (the paper's simulator and robot)
    it follows the shortest path edge by edge, observes every node it passes, stops as soon as
    the last object is found, and asks the policy again at every node.

Conventions: the hunt starts with a free observation of the start node (an object placed at
the start is found at cost 0); a move to the current node is an error; a hunt whose state
repeats without progress is a loop and raises :class:`~sh_opt.errors.PolicyError`.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .belief import Belief
from .errors import PolicyError
from .instance import Instance
from .policies.base import Policy

__all__ = [
    "MOVEMENTS", "HuntRecord", "check_movement", "check_target", "found_at", "found_masks",
    "step", "run_hunt",
]

MOVEMENTS = ("direct", "walk")


def check_movement(movement: str) -> str:
    """Return ``movement`` if it is a known movement model, else raise ``ValueError``."""
    if movement not in MOVEMENTS:
        raise ValueError(f"unknown movement {movement!r}; expected one of {', '.join(MOVEMENTS)}")
    return movement


@dataclass(frozen=True)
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
        Wall time spent in the policy's decisions.
    """

    cost: float
    path: tuple[int, ...]
    visits: int
    decision_time_s: float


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


def check_target(instance: Instance, policy: Policy, target: object) -> int:
    """``target`` as a node index, or :class:`PolicyError` if the policy chose no node."""
    if isinstance(target, bool) or not isinstance(target, (int, np.integer)) or not (
        0 <= target < instance.n_nodes
    ):
        raise PolicyError(f"policy {policy.name!r} chose {target!r}, not a node index")
    return int(target)


def step(instance: Instance, movement: str, node: int, target: int) -> int:
    """The node the robot moves to next when heading for ``target``."""
    if target == node:
        raise PolicyError(f"policy chose the current node {instance.nodes[node]!r}")
    if not np.isfinite(instance.cost[node, target]):
        raise PolicyError(f"policy chose node {instance.nodes[target]!r}, which cannot be "
                          f"reached from {instance.nodes[node]!r}")
    if movement == "walk":
        return int(instance.next_hop[node, target])
    return target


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
        The instance; ``policy.prepare(instance)`` must have been called.
    policy
        The policy. A clairvoyant policy is told the arrangement first.
    arrangement
        Index of each object's true placement.
    movement
        ``"direct"`` or ``"walk"``.
    """
    check_movement(movement)
    if policy.clairvoyant:
        policy.reveal(arrangement)
    found = found_masks(instance, arrangement)
    belief = Belief.prior(instance).observe_mask(
        instance.start, found.get(instance.start, 0)
    )
    cost = 0.0
    path = [instance.start]
    spent = 0.0
    seen_states = {belief.key}
    while not belief.done:
        t0 = time.perf_counter()
        target = policy.choose(belief)
        spent += time.perf_counter() - t0
        nxt = step(instance, movement, belief.node, check_target(instance, policy, target))
        cost += float(instance.cost[belief.node, nxt])
        belief = belief.observe_mask(nxt, found.get(nxt, 0))
        path.append(nxt)
        if belief.key in seen_states:
            raise PolicyError(
                f"policy {policy.name!r} loops: back at node {instance.nodes[nxt]!r} "
                "with nothing new observed"
            )
        seen_states.add(belief.key)
    return HuntRecord(cost=cost, path=tuple(path), visits=len(path) - 1, decision_time_s=spent)
