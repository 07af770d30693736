"""``mcts``'s closed-loop check of the root's decision (``root_rollout``): a rollout of the
skip-order base over sampled arrangements.

After the search, the root's best few actions by the tree's ``Q`` and the first node of the
root's planned order are scored by the closed-loop cost of "move to ``a``, then follow the
root's order without ``a``, re-optimised as an open path from ``a``
(:func:`~sh_opt.policies._order_kernels.improve_path`), skipping every node that can show
nothing any more, until everything is found" (the skip cost of
:func:`~sh_opt.policies._order_kernels.skip_cost`), estimated on ``n_samples`` arrangements
drawn from the root's belief with one matrix of uniforms from the root's key (common random
numbers for every candidate; a function of the key, so the decision stays one). The least
wins; ties keep the tree's choice. This is a one-step Bertsekas rollout of the closed-loop
base policy restricted to the tree's proposals: the tree proposes, the closed-loop rollout
disposes.

Why. The tree's values are open-loop (``plan`` leaves): they pay every arc of a leaf's order
while anything is unfound, while the hunt skips the nodes that became useless. Where the tree
deviates from its plan's first node, it does so on open-loop values; the check asks whether the
deviation still pays closed loop (``formulations/anytime.md`` §4.4).

No Bayes' rule here: the posterior is the belief's (``placement_posterior``).
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief
from ..instance import Instance
from ._lookahead import key_stream
from ._order_skip import SkipOrder

__all__ = ["RootRollout", "ROLLOUT_SAMPLES", "ROLLOUT_MOVES"]

#: Sampled arrangements of the check (one matrix of uniforms per root key).
ROLLOUT_SAMPLES = 128

#: At most this many 2-opt / or-opt moves re-optimise a continuation from its first node.
ROLLOUT_MOVES = 1000


class RootRollout:
    """The closed-loop check of one prepared instance (see the module docstring).

    Parameters
    ----------
    instance
        The instance.
    top
        How many of the root's actions, best by the tree's ranking, are checked (besides
        the plan's first node).
    n_samples
        Sampled arrangements.
    seed
        Seed of the uniforms (with the root's key).
    """

    def __init__(self, instance: Instance, top: int, n_samples: int = ROLLOUT_SAMPLES,
                 seed: int = 0) -> None:
        if not (isinstance(top, int) and top >= 1):
            raise ValueError(f"top={top!r} not understood; expected >= 1")
        if not (isinstance(n_samples, int) and n_samples >= 1):
            raise ValueError(f"n_samples={n_samples!r} not understood; expected >= 1")
        self.top = top
        self.n_samples = n_samples
        self.seed = seed
        self.skip = SkipOrder(instance)
        self.checked = 0
        self.overruled = 0

    def values(self, belief: Belief, plan: np.ndarray,
               proposals: list[int]) -> list[float]:
        """Closed-loop cost of each proposal: move there, then the re-optimised rest of
        ``plan`` (every candidate once) with skipping, on the key's sampled arrangements."""
        from . import _order_kernels as kern

        u = key_stream(self.seed, belief.key, salt=4).random(
            (self.n_samples, belief.instance.n_objects))
        col, truepl = self.skip.samples(belief, u)
        arrays = self.skip._arrays(belief, col, truepl)
        plan = np.ascontiguousarray(plan, dtype=np.int64)
        out = []
        for a in proposals:
            rest = plan[plan != a]
            if len(rest) > 1:
                rest = kern.improve_path(rest, int(a), self.skip.cost, ROLLOUT_MOVES)[0]
            order = np.concatenate([[a], rest]).astype(np.int64)
            out.append(float(kern.skip_cost(order, *arrays)))
        return out

    def choose(self, belief: Belief, plan: np.ndarray, ranked: list[int]) -> int:
        """The proposal of least closed-loop cost among the first :attr:`top` of ``ranked``
        (the tree's ranking, best first) and ``plan[0]``; ties keep the earlier one."""
        proposals = list(dict.fromkeys([*ranked[: self.top], int(plan[0])]))
        if len(proposals) == 1:
            return proposals[0]
        vals = self.values(belief, plan, proposals)
        best = 0
        for i in range(1, len(vals)):
            if vals[i] < vals[best] - 1e-9 * (1.0 + abs(vals[best])):
                best = i
        self.checked += 1
        self.overruled += best != 0
        return proposals[best]
