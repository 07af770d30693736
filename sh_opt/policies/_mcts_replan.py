"""``mcts(root_replan=K)`` without the tree: a one-step rollout of a closed-loop,
re-planning base over the root's best first nodes.

The proposals: the first node of the root's planned order (the default decision) and the
other nodes among the plan's first :data:`REPLAN_WINDOW` positions and the
:data:`REPLAN_NEAREST` candidates nearest the robot, ranked by the sampled skip cost of "go
there, then the rest of the plan re-optimised as an open path from there"
(:func:`~sh_opt.policies._order_kernels.skip_cost` on the same arrangements); the ``K`` best
(the plan's first node always among them) are scored by the closed-loop cost of the
*re-planning* base from that start (:func:`~sh_opt.policies._order_replan.replan_cost`: after
every find that makes nodes useless, the rest is re-optimised from the robot's node), on
``n_samples`` arrangements drawn from the root's belief with one matrix of uniforms from its
key (common random numbers, a function of the key, so the decision stays one). The least wins;
ties (relative 1e-9) keep the plan's first node.

Why (Bertsekas' rollout): with exact values the rollout of a base policy is never worse than
the base in expectation; here the base is the re-planning follower, the proposals are few and
the values are estimated, so whether it beats the kicked plan's first node is measured
(``formulations/anytime.md`` §4.6).

No Bayes' rule here: the posterior is the belief's (``placement_posterior``).
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief
from ..instance import Instance
from ._lookahead import key_stream
from ._order_skip import SkipOrder

__all__ = ["RootReplan", "REPLAN_SAMPLES", "REPLAN_MOVES", "REPLAN_WINDOW", "REPLAN_NEAREST"]

#: Sampled arrangements of the rollout (one matrix of uniforms per root key).
REPLAN_SAMPLES = 64

#: At most this many 2-opt / or-opt moves per re-optimisation inside the rollout.
REPLAN_MOVES = 200

#: Proposals come from the plan's first this-many positions and ...
REPLAN_WINDOW = 8

#: ... the this-many candidates nearest the robot.
REPLAN_NEAREST = 4


class RootReplan:
    """The re-planning rollout of one prepared instance (see the module docstring).

    Parameters
    ----------
    instance
        The instance.
    top
        How many proposals (the plan's first node included) are scored by the rollout.
    n_samples
        Sampled arrangements.
    seed
        Seed of the uniforms (with the root's key).
    moves
        At most this many moves per re-optimisation inside the rollout.
    start_moves
        At most this many moves re-optimise the rest of the plan from each proposal before
        the rollout (``None``: ``moves``; 0: the plan without the proposal, as it is, so every
        proposal continues with the same order).
    nearest
        Proposals also come from this many candidates nearest the robot (``None``:
        :data:`REPLAN_NEAREST`).
    """

    def __init__(self, instance: Instance, top: int, n_samples: int = REPLAN_SAMPLES,
                 seed: int = 0, moves: int = REPLAN_MOVES, start_moves: int | None = None,
                 nearest: int | None = None) -> None:
        if not (isinstance(top, int) and top >= 1):
            raise ValueError(f"root_replan={top!r} not understood; expected >= 1")
        if not (isinstance(n_samples, int) and n_samples >= 1):
            raise ValueError(f"replan_samples={n_samples!r} not understood; expected >= 1")
        self.top = top
        self.n_samples = n_samples
        self.seed = seed
        self.moves = int(moves)
        self.start_moves = self.moves if start_moves is None else int(start_moves)
        self.nearest = REPLAN_NEAREST if nearest is None else int(nearest)
        self.skip = SkipOrder(instance)
        self.checked = 0
        self.overruled = 0

    def _arrays(self, belief: Belief) -> tuple:
        u = key_stream(self.seed, belief.key, salt=9).random(
            (self.n_samples, belief.instance.n_objects))
        col, truepl = self.skip.samples(belief, u)
        return self.skip._arrays(belief, col, truepl)

    def _start(self, plan: np.ndarray, a: int) -> np.ndarray:
        """``a``, then the rest of ``plan`` re-optimised as an open path from ``a``."""
        from . import _order_kernels as kern

        rest = plan[plan != a]
        if len(rest) > 1 and self.start_moves:
            rest = kern.improve_path(rest, int(a), self.skip.cost, self.start_moves)[0]
        return np.concatenate([[a], rest]).astype(np.int64)

    def proposals(self, belief: Belief, plan: np.ndarray, arrays: tuple) -> list[int]:
        """The plan's first node, then the ``top - 1`` other nodes of the window of least
        skip cost (ties: window order)."""
        from . import _order_kernels as kern

        plan = np.ascontiguousarray(plan, dtype=np.int64)
        near = plan[np.argsort(self.skip.cost[belief.node, plan], kind="stable")]
        pool = list(dict.fromkeys([int(x) for x in plan[:REPLAN_WINDOW]]
                                  + [int(x) for x in near[:self.nearest]]))
        first, others = pool[0], pool[1:]
        if self.top == 1 or not others:
            return [first]
        vals = [float(kern.skip_cost(self._start(plan, a), *arrays)) for a in others]
        keep = sorted(range(len(others)), key=lambda i: (vals[i], i))[: self.top - 1]
        return [first] + [others[i] for i in keep]

    def values(self, belief: Belief, plan: np.ndarray, proposals: list[int],
               arrays: tuple | None = None) -> list[float]:
        """Closed-loop cost of each proposal under the re-planning base (module docstring)."""
        from ._order_replan import replan_cost

        arrays = self._arrays(belief) if arrays is None else arrays
        plan = np.ascontiguousarray(plan, dtype=np.int64)
        return [float(replan_cost(self._start(plan, a), *arrays, self.moves))
                for a in proposals]

    def choose(self, belief: Belief, plan: np.ndarray) -> int:
        """The proposal of least re-planning closed-loop cost; ties keep ``plan[0]``."""
        if len(plan) < 2:
            return int(plan[0])
        arrays = self._arrays(belief)
        props = self.proposals(belief, plan, arrays)
        if len(props) == 1:
            return props[0]
        vals = self.values(belief, plan, props, arrays)
        best = 0
        for i in range(1, len(vals)):
            if vals[i] < vals[best] - 1e-9 * (1.0 + abs(vals[best])):
                best = i
        self.checked += 1
        self.overruled += best != 0
        return props[best]
