"""A stepping session: drive any policy one decision at a time, as a robot does.

>>> import sh_opt
>>> inst = sh_opt.Instance.from_matrix([[0, 2], [2, 0]], {"mug": {"1": 1.0}})
>>> s = sh_opt.start(inst, "proximity")
>>> s.observe("0", [])          # what the robot sees at the start
>>> s.next_node()
'1'
>>> s.observe("1", ["mug"]); s.done
True
"""

from __future__ import annotations

import os
from collections.abc import Iterable

import numpy as np

from .belief import Belief
from .errors import ObservationError
from .hunt import HuntStep, check_movement, check_prepared, policy_rng, prepare_policy
from .instance import Instance
from .policies.base import Policy, resolve

__all__ = ["Session", "start", "load_policy"]


def load_policy(path: str | os.PathLike[str]) -> Policy:
    """A saved policy (``OptimalPolicy.load``, the Bayes-optimal policy ``sh-opt solve`` saved).

    Raises
    ------
    PolicyError
        If the file is not a saved policy (or is damaged).
    """
    from .policies.optimal import OptimalPolicy

    return OptimalPolicy.load(path)


class Session:
    """One hunt driven from outside (a ROS node, a socket server, a notebook).

    The robot reports what it sees with :meth:`observe` and asks :meth:`next_node` where to go.
    Until the start node has been observed, :meth:`next_node` returns the start node (look
    around first, at no cost). With ``movement="walk"`` the answer is the next node on the way
    (re-decided at every node); with ``"direct"`` it is the policy's target, and
    :meth:`route_to` gives the nodes to drive through. Every decision goes through the hunt
    step :class:`sh_opt.hunt.HuntStep` (so a policy prepared for another instance is refused).

    Parameters
    ----------
    instance
        The instance.
    policy
        A policy, a policy class, a registry name, or the path (``pathlib.Path``) of a saved
        policy (:func:`load_policy`; used as saved, not prepared again). Clairvoyant policies
        cannot be driven this way.
    movement
        ``"direct"`` (default) or ``"walk"``.
    seed
        Seed of the policy's generator (:func:`sh_opt.hunt.policy_rng`); ``None``: fresh
        entropy.
    """

    def __init__(
        self, instance: Instance, policy: Policy | str | os.PathLike[str],
        movement: str = "direct", *, seed: int | np.random.SeedSequence | None = None,
    ) -> None:
        self.instance = instance
        self.movement = check_movement(movement)
        if isinstance(policy, os.PathLike):
            self.policy = load_policy(policy)
            check_prepared(self.policy, instance)
        else:
            pols = resolve(policy)
            if len(pols) != 1:
                raise ValueError(f"a session drives one policy, got {len(pols)}")
            self.policy = pols[0]
        if self.policy.clairvoyant:
            raise ObservationError(
                f"policy {self.policy.name!r} needs the hidden arrangement; "
                "it cannot drive a real hunt"
            )
        if not isinstance(policy, os.PathLike):
            prepare_policy(self.policy, instance, policy_rng(seed, self.policy.name))
        self._step = HuntStep(instance, self.policy, self.movement)
        self.belief = Belief.prior(instance)
        self.travelled = 0.0
        self.path: list[int] = []

    @property
    def done(self) -> bool:
        """Whether every object has been found."""
        return self.belief.done

    def observe(self, node: int | str, found_objects: Iterable[int | str] = ()) -> None:
        """Report that the robot is at ``node`` and sees ``found_objects`` there.

        Raises
        ------
        TypeError
            If ``found_objects`` is a single string (``"mug"`` for ``["mug"]``) or not a
            collection of object names or indices.
        ObservationError
            For an unknown node or object, an observation the belief says is impossible, or
            an observation after the hunt is over.
        """
        if isinstance(found_objects, (str, bytes)):
            raise TypeError(
                f"found_objects must be a list of object names or indices, got the string "
                f"{found_objects!r}; write [{found_objects!r}]"
            )
        if not isinstance(found_objects, Iterable):
            raise TypeError(
                "found_objects must be a list of object names or indices, got "
                f"{type(found_objects).__name__} {found_objects!r}"
            )
        if self.belief.done:
            last = self.instance.nodes[self.belief.node]
            raise ObservationError(
                f"the hunt is over (every object was found, the last at {last!r}); observation "
                f"at {node!r} refused; start a new session for a new hunt"
            )
        before = self.belief  # the prior belief stands at the start node
        self.belief = before.observe(node, list(found_objects))
        self.travelled += float(self.instance.cost[before.node, self.belief.node])
        self.path.append(self.belief.node)

    def next_node(self) -> str | None:
        """Name of the node to go to next, or ``None`` once every object is found."""
        if not self.path:
            return self.instance.nodes[self.instance.start]
        if self.belief.done:
            return None
        nxt, _, _ = self._step.decide_move(self.belief)
        return self.instance.nodes[nxt]

    def route_to(self, node: int | str) -> list[str]:
        """Node names of a shortest path on the map from the current node to ``node``."""
        n = self.belief._node(node)
        return [self.instance.nodes[i] for i in self.instance.route(self.belief.node, n)]


def start(
    instance: Instance, policy: Policy | str | os.PathLike[str], movement: str = "direct",
    *, seed: int | np.random.SeedSequence | None = None,
) -> Session:
    """Start a stepping session (see :class:`Session`)."""
    return Session(instance, policy, movement, seed=seed)
