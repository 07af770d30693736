"""``dqn`` and ``dqn-nomap``: the paper's Deep Q-Network policy (Section IV-A, Alg. "DQN").

The network is trained on one instance in :meth:`DQN.prepare` (the belief-state MDP of
:mod:`sh_opt.rl.env`, DQN with experience replay of :mod:`sh_opt.rl.train`, the paper's
hyper-parameters by default) and :meth:`DQN.choose` returns the node of highest Q-value among
the nodes that may still show an unfound object. Two inputs, as in the paper's experiment:

``dqn`` (``use_map=True``, the paper's *DQN+Map*)
    ``p_any`` of every node and the shortest-path costs from the current node (length ``2n``);
``dqn-nomap`` (``use_map=False``, the paper's *DQN*)
    the per-object probabilities of every node, the current node (one-hot) and the objects
    still to find.

Our deviation from the paper: its network scores every node; we mask the arg-max (in training
and when deciding) to the nodes with ``p_any > 0``, so the policy never moves to a node that
cannot help, never loops, and every hunt ends in at most ``|support|`` moves.

Training costs about a minute per instance at the paper's budget, so, like the reference
implementations, both names are left out of ``all`` (``Policy.reference``): ask for them by
name. PyTorch is needed for :meth:`DQN.prepare` only, and imported there
(``pip install 'sh_opt[dqn]'``); importing sh_opt does not import it.

>>> import sh_opt
>>> inst = sh_opt.Instance.from_matrix(
...     [[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"mug": {"1": 0.5, "2": 0.5}})
>>> pol = sh_opt.policies.get("dqn", epochs=2, steps_per_epoch=200, test_episodes=20)
>>> sh_opt.evaluate(inst, pol).expected_cost   # node 1 first, then node 2 half of the time
1.5
"""

from __future__ import annotations

from typing import Any

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from .base import Policy, register, select

__all__ = ["DQN", "DQNNoMap"]


@register
class DQN(Policy):
    """Deep Q-Network trained on the instance (the paper's DQN+Map by default).

    Parameters
    ----------
    use_map : bool
        ``True``: input ``(p_any, costs from the current node)``; ``False``: per-object
        probabilities, current node one-hot, objects left (the paper's DQN without map).
    epochs, steps_per_epoch : int
        Training budget (paper: 40 epochs of 2000 steps).
    test_episodes : int
        Greedy test hunts after each epoch, on fixed arrangements; the best epoch's weights are
        kept (paper: 200).
    batch_size, buffer_size : int
        Replay batch and buffer (paper: 64, 20000).
    lr : float
        Adam's initial learning rate, decaying linearly to 0 (paper: 0.05).
    gamma : float
        Discount factor, used in training only (paper: 0.95).
    eps_start, eps_decay, eps_final : float
        Epsilon-greedy exploration: ``eps_start`` less ``eps_decay`` per epoch, at least
        ``eps_final`` (paper: 1, 0.1, 0.02).
    hidden : tuple of int
        Widths of the ReLU hidden layers (paper: two of 16).
    target_update : int
        Gradient steps between target-network copies (ours; the paper does not say; 0: none).
    seed : int
        Fixes the initial weights, the episodes and the exploration: same seed, same policy.
    """

    name = "dqn"
    reference = True  # training is expensive: not part of `all`

    def __init__(
        self,
        use_map: bool = True,
        *,
        epochs: int = 40,
        steps_per_epoch: int = 2000,
        test_episodes: int = 200,
        batch_size: int = 64,
        buffer_size: int = 20000,
        lr: float = 0.05,
        gamma: float = 0.95,
        eps_start: float = 1.0,
        eps_decay: float = 0.1,
        eps_final: float = 0.02,
        hidden: tuple[int, ...] = (16, 16),
        target_update: int = 100,
        seed: int = 0,
    ) -> None:
        self.use_map = use_map
        self.epochs = epochs
        self.steps_per_epoch = steps_per_epoch
        self.test_episodes = test_episodes
        self.batch_size = batch_size
        self.buffer_size = buffer_size
        self.lr = lr
        self.gamma = gamma
        self.eps_start = eps_start
        self.eps_decay = eps_decay
        self.eps_final = eps_final
        self.hidden = hidden
        self.target_update = target_update
        self.seed = seed

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        """Train the Q-network on ``instance`` (the whole training budget).

        Training is deterministic per seed, so a second call on the same instance object with
        unchanged settings keeps the trained network (``sh_opt.evaluate`` and
        ``sh_opt.simulate`` call ``prepare`` again on the policy object they are given).

        Raises
        ------
        PolicyError
            If PyTorch is not installed (the message says ``pip install 'sh_opt[dqn]'``).
        ValueError
            If a setting is out of range.
        """
        from ..rl.env import HuntEnv
        from ..rl.train import import_torch, train

        import_torch()  # fail before any work, with the install hint
        params = self.get_params()
        if self.instance_ is instance and getattr(self, "settings_", None) == params:
            return  # trained on this very instance already; training again gives the same net
        settings = dict(params)
        env = HuntEnv(instance, use_map=bool(params.pop("use_map")))
        result = train(env, **params)
        self.env_, self.result_, self.settings_ = env, result, settings
        super().prepare(instance, rng)

    def choose(self, belief: Belief) -> int:
        if self.instance_ is None or belief.instance.n_nodes != self.instance_.n_nodes:
            raise PolicyError(f"policy {self.name!r} was not trained on this instance; "
                              "call prepare(instance) first")
        from ..rl.env import observation
        from ..rl.train import q_values

        cand = belief.candidates
        q = q_values(self.result_.layers, observation(belief, self.use_map, self.env_.scale))
        return select(cand, -q[cand].astype(float))

    def info(self) -> dict[str, Any]:
        r = getattr(self, "result_", None)
        if r is None:
            return {}
        return {
            "method": "dqn+map" if self.use_map else "dqn",
            "train_time_s": r.train_time_s,
            "steps": r.steps,
            "best_epoch": r.best_epoch,
            "best_test_cost": min(r.test_costs) if r.test_costs else None,
            "test_costs": list(r.test_costs),
        }


@register
class DQNNoMap(DQN):
    """The paper's *DQN* without map: :class:`DQN` with ``use_map=False`` by default."""

    name = "dqn-nomap"

    def __init__(self, use_map: bool = False, **settings: Any) -> None:
        super().__init__(use_map, **settings)
