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

from collections.abc import Iterable

from .belief import Belief
from .errors import ObservationError
from .hunt import check_movement, step
from .instance import Instance
from .policies.base import Policy, get

__all__ = ["Session", "start"]


class Session:
    """One hunt driven from outside (a ROS node, a socket server, a notebook).

    The robot reports what it sees with :meth:`observe` and asks :meth:`next_node` where to go.
    Until the start node has been observed, :meth:`next_node` returns the start node (look
    around first, at no cost). With ``movement="walk"`` the answer is the next node on the way
    (re-decided at every node); with ``"direct"`` it is the policy's target, and
    :meth:`route_to` gives the nodes to drive through.

    Parameters
    ----------
    instance
        The instance.
    policy
        A policy or a registry name. Clairvoyant policies cannot be driven this way.
    movement
        ``"direct"`` (default) or ``"walk"``.
    """

    def __init__(self, instance: Instance, policy: Policy | str, movement: str = "direct") -> None:
        self.instance = instance
        self.movement = check_movement(movement)
        self.policy = get(policy)
        if self.policy.clairvoyant:
            raise ObservationError(
                f"policy {self.policy.name!r} needs the hidden arrangement; "
                "it cannot drive a real hunt"
            )
        self.policy.prepare(instance)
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
        ObservationError
            For an unknown node or object, or an observation the belief says is impossible.
        """
        before = self.belief  # the prior belief stands at the start node
        self.belief = before.observe(node, found_objects)
        self.travelled += float(self.instance.cost[before.node, self.belief.node])
        self.path.append(self.belief.node)

    def next_node(self) -> str | None:
        """Name of the node to go to next, or ``None`` once every object is found."""
        if not self.path:
            return self.instance.nodes[self.instance.start]
        if self.belief.done:
            return None
        target = self.policy.choose(self.belief)
        return self.instance.nodes[step(self.instance, self.movement, self.belief.node, target)]

    def route_to(self, node: int | str) -> list[str]:
        """Node names of a shortest path on the map from the current node to ``node``."""
        n = self.belief._node(node)
        return [self.instance.nodes[i] for i in self.instance.route(self.belief.node, n)]


def start(instance: Instance, policy: Policy | str, movement: str = "direct") -> Session:
    """Start a stepping session (see :class:`Session`)."""
    return Session(instance, policy, movement)
