"""Reinforcement learning on one instance: the belief-state MDP and DQN training.

:mod:`sh_opt.rl.env` needs only NumPy; :mod:`sh_opt.rl.train` imports PyTorch when it trains
(``pip install 'sh_opt[dqn]'``). The policy that uses them is ``dqn``
(:mod:`sh_opt.policies.dqn`).
"""

from .env import HuntEnv, cost_scale, observation

__all__ = ["HuntEnv", "cost_scale", "observation"]
