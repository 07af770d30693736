"""The scavenger hunt as an MDP over belief states (the paper's Section IV-A), for RL training.

State: the belief (:class:`~sh_opt.belief.Belief`: the posterior over the objects' placements
and the robot's node). Action: a node; only nodes with ``p_any > 0`` are allowed (the action
mask). Reward: minus the travel cost of the move, divided by :attr:`HuntEnv.scale`. Terminal:
every object found. Each episode draws an arrangement from the prior and starts, as every hunt
in sh_opt does (:func:`sh_opt.run_hunt`), with a free observation of the start node.

Every state update goes through :meth:`Belief.observe_mask`; transitions are memoised by
``belief.key`` (equal keys are equal beliefs), so a state is built and encoded once.

The interface follows Gymnasium's ``Env`` (``reset(seed=...) -> (obs, info)``, ``step(action)
-> (obs, reward, terminated, truncated, info)``) without depending on it; ``info["mask"]`` is
the boolean action mask of the new state.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..hunt import HuntStep, found_masks, sample_arrangements
from ..instance import Instance

__all__ = ["HuntEnv", "observation", "cost_scale"]


def cost_scale(instance: Instance) -> float:
    """Largest travel cost between the start and the support nodes (1 if all are 0).

    Rewards and map features are divided by it, so they lie in [-1, 0] and [0, 1]; dividing
    every reward by one positive constant leaves the optimal policy unchanged.
    """
    nodes = sorted({instance.start, *instance.support})
    sub = instance.cost[np.ix_(nodes, nodes)]
    top = float(sub[np.isfinite(sub)].max(initial=0.0))
    return top if top > 0 else 1.0


def observation(belief: Belief, use_map: bool, scale: float) -> np.ndarray:
    """The network input for a belief (float32).

    ``use_map=True`` (the paper's DQN+Map): ``(p_any[0..n-1], cost[node, 0..n-1] / scale)``,
    length ``2n``; the current node is the one at cost 0. ``use_map=False`` (the paper's DQN):
    the ``(n_objects, n)`` matrix of per-object probabilities ``node_prob`` (row-major), the
    one-hot current node and the 0/1 vector of the objects still to find, length
    ``n (k + 1) + k``.
    """
    inst = belief.instance
    if use_map:
        parts = [belief.p_any, inst.cost[belief.node] / scale]
    else:
        here = np.zeros(inst.n_nodes)
        here[belief.node] = 1.0
        todo = np.array([0.0 if belief.found >> k & 1 else 1.0 for k in range(inst.n_objects)])
        parts = [belief.node_prob.ravel(), here, todo]
    return np.concatenate(parts).astype(np.float32)


class HuntEnv:
    """One instance as an episodic environment over belief states.

    Parameters
    ----------
    instance : Instance
        The instance.
    use_map : bool
        Which observation to build (see :func:`observation`).
    """

    def __init__(self, instance: Instance, use_map: bool = True) -> None:
        self.instance = instance
        self.use_map = use_map
        self.scale = cost_scale(instance)
        self.n_actions = instance.n_nodes
        self.obs_size = len(observation(Belief.prior(instance), use_map, self.scale))
        self._hunt_step = HuntStep(instance)  # the shared hunt step (movement: direct)
        self._states: dict[tuple[int, int, int], tuple[Belief, np.ndarray, np.ndarray]] = {}
        self._rng = np.random.default_rng()
        self.belief: Belief | None = None
        self.arrangement: tuple[int, ...] = ()
        self._found: dict[int, int] = {}

    # ------------------------------------------------------------------ states
    def state(self, belief: Belief) -> tuple[Belief, np.ndarray, np.ndarray]:
        """``(belief, observation, mask)`` for a belief, memoised by ``belief.key``."""
        hit = self._states.get(belief.key)
        if hit is None:
            mask = belief.p_any > 0
            mask.setflags(write=False)
            hit = (belief, observation(belief, self.use_map, self.scale), mask)
            self._states[belief.key] = hit
        return hit

    def _child(self, belief: Belief, node: int) -> Belief:
        found = self._found.get(node, 0)
        key = (node, belief.visited | 1 << node, belief.found | found)
        hit = self._states.get(key)
        return hit[0] if hit is not None else belief.observe_mask(node, found)

    def sample_arrangement(self) -> tuple[int, ...]:
        """One arrangement drawn from the prior with the environment's generator (the one
        prior sampler, :func:`sh_opt.hunt.sample_arrangements`)."""
        return tuple(int(j) for j in sample_arrangements(self.instance, 1, self._rng)[0])

    # ------------------------------------------------------------------ Env API
    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        """Start an episode: draw an arrangement (or take ``options["arrangement"]``).

        The generator is re-seeded only when ``seed`` is given. The start node is observed
        for free; the episode may therefore be over at once (``info["done"]``).
        """
        if seed is not None:
            self._rng = np.random.default_rng(seed)
        arr = (options or {}).get("arrangement")
        self.arrangement = tuple(int(j) for j in arr) if arr is not None else (
            self.sample_arrangement()
        )
        self._found = found_masks(self.instance, self.arrangement)
        start = self.instance.start
        self.belief = self._child(Belief.prior(self.instance), start)
        belief, obs, mask = self.state(self.belief)
        return obs, {"mask": mask, "done": belief.done}

    def step(self, action: int) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """Move to node ``action`` and observe it, through the shared hunt step
        (:class:`sh_opt.hunt.HuntStep`: the move and its cost, then the Bayes update).

        Raises
        ------
        PolicyError
            If ``action`` is not a node with ``p_any > 0`` or the episode is over.
        """
        b = self.belief
        if b is None or b.done:
            raise PolicyError("step() on a finished episode; call reset() first")
        _, _, mask = self.state(b)
        if not (0 <= action < self.n_actions and mask[action]):
            raise PolicyError(f"action {action!r} is not a node worth visiting")
        nxt, cost = self._hunt_step.move(b.node, int(action))
        reward = -cost / self.scale
        self.belief, obs, new_mask = self.state(self._child(b, nxt))
        return obs, reward, self.belief.done, False, {"mask": new_mask}
