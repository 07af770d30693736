"""``mcts``: Monte-Carlo tree search on the exact belief (no particles).

The tree alternates decision nodes (a belief, identified by ``belief.key``; equal keys are one
node, so the tree is a DAG of transpositions) and chance nodes (a move to a candidate node),
whose children are *all* the outcomes of looking there, with their exact probabilities
(:func:`sh_opt.belief.outcome_distribution`) — or, for a move with more than ``max_outcomes``
outcomes (many objects visible at one node), outcomes drawn from the exact belief one at a
time (double progressive widening; values self-normalised over the drawn outcomes). One
simulation:

1. **select**: from the root, at each decision node with ``N`` visits, if fewer than
   ``ceil(widening * N ** widening_exponent)`` actions are open (progressive widening), open
   the next one in a fixed order (the rollout policy's choice first, then by travel cost over
   ``p_any``) and stop; else take the action minimising the lower confidence bound
   :math:`Q(b, a) - c \\, V(b) \\sqrt{\\ln N / n_a}` (UCB1 for costs, scaled by the node's
   value so ``c`` has no unit) and descend into one outcome drawn with its exact probability;
2. **evaluate**: every outcome of an opened action becomes a node whose value is the rollout
   policy's cost-to-go (:class:`~sh_opt.policies._lookahead.CostToGo`: by default the
   ``open-loop`` estimate of ``salesman-replan``'s path up to :data:`PLAN_SUPPORT` support
   nodes) or, beyond, the ``plan`` leaf (:class:`~sh_opt.policies._mcts_plan.PlanLeaf`: the
   parent's planned order without the visited node, scored open loop in one compiled pass;
   the root's order is the base's path, or beyond :data:`TOUR_SUPPORT` the ``salesman``
   tour restricted to the candidates, re-optimised as an open path by an iterated local
   search (``path_kicks``; by default beyond :data:`FOLLOW_SUPPORT`, kicks kept by the
   order's sampled closed-loop cost), improved by insertion moves);
3. **back up** along the path with full Bellman backups (DP-UCT, Keller & Helmert 2013):
   :math:`Q(b, a) = e_{n a} + \\sum_m p_m V(b \\oplus m)`, :math:`V(b) = \\min_a Q(b, a)` over
   the open actions. Exact chance nodes make these expectations exact, so no sampling noise
   enters the values from the outcomes; only the choice of which outcome to refine is random.

The decision is the open action of least ``Q`` at the root (ties: more visits, then shorter
travel, then node order). Beyond :data:`FOLLOW_SUPPORT` (60) support nodes the default is no
tree at all (``tree=None``): the decision is the first node of the root's planned order, which
on the TPP-derived hunts and at 90 support measured cheaper than the tree's deviations from it
(``formulations/anytime.md`` §4.5).

Determinism: with a simulation budget (``time_budget_s=None``) the random stream of a search
is ``key_stream(seed, root key)`` and a fresh tree is built from the root, so the decision is
a function of the belief key and ``sh_opt.evaluate`` scores it exactly. With ``reuse=True``
the subtree of the reached belief is kept between decisions (a stepping session, a hunt): the
decision then depends on the hunt so far, and with a time budget on the machine's speed; in
both cases ``deterministic`` is ``False`` and evaluation is by Monte-Carlo. Key-determined
work (the cost-to-go of a belief, the rollout policy's decisions, the root's plan) is
memoised across decisions in every mode; ``plan`` leaf values depend on the parent they were
created from and live in the tree only. ``prepare`` starts afresh; a belief of another
instance is refused.
"""

from __future__ import annotations

import math
import time
from typing import Any, ClassVar

import numpy as np

from ..belief import Belief, _has_alive_elsewhere, outcome_distribution
from ..errors import PolicyError
from ..instance import Instance
from ._endgame import ENDGAME_OBJECTS, EndGame
from ._lookahead import ESTIMATORS, MEMO_LIMIT, CostToGo, base_settings, key_stream, prepared
from ._mcts_plan import PATH_OBJECTIVES, ROOT_SEARCHES, PlanLeaf, improved_tour
from ._mcts_replan import REPLAN_SAMPLES, RootReplan
from ._mcts_rollout import ROLLOUT_SAMPLES, RootRollout
from .base import Policy, get, register, select
from .rollout import check_base, check_settings, too_slow

__all__ = ["MCTS", "MCTS_ESTIMATORS"]

#: The leaf estimators of ``mcts``: those of :class:`~sh_opt.policies._lookahead.CostToGo` and
#: ``plan`` (:class:`~sh_opt.policies._mcts_plan.PlanLeaf`).
MCTS_ESTIMATORS = (*ESTIMATORS, "plan")

#: ``estimator=None`` means ``open-loop`` up to this many support nodes and ``plan`` beyond:
#: ``open-loop`` is the stronger leaf where a decision can afford it (exact expected costs,
#: 200 simulations: 4 x 3 hunt 2865.8 vs 2899.2, hard-6x3-s0 5020.5 vs 5275.3; 5 x 3 4069.5
#: vs 4066.2), ``plan`` the one that fits in a second beyond (0.2 s of ``open-loop`` per new
#: node at 90 support against tens of microseconds; ``formulations/anytime.md``).
PLAN_SUPPORT = 30

#: ``tour=None`` means the ``salesman`` tour seeds the root's order beyond this many support
#: nodes. Paired hunts (mcts, 200 simulations, vs the ``salesman`` policy): TPP-100 (86
#: support, 4 hunts) +1.9% without the tour, -4.0% [-6.1%, -1.8%] with it; TPP-50 (48
#: support, 10 hunts) -4.1% without, -2.5% with. The compiled 2-opt path of ``salesman-replan``
#: is good at 48 candidates and falls behind OR-Tools' tour beyond.
TOUR_SUPPORT = 60

#: ``path_kicks=None`` means :data:`PATH_KICKS` kicks beyond this many support nodes (where the
#: root's order gets no insertion scans: ``_mcts_plan.PASSES_MAX_CANDIDATES``), none up to it.
#: Paired hunts (``formulations/anytime.md`` §4.4): TPP-250 (155 support) -6.30% against
#: ``salesman`` over 16 hunts with the kicks, -4.77% without; at 86 support (TPP-100) the
#: default's insertion scans already re-optimise the order and the kicks did not help.
KICK_SUPPORT = 100

#: ``tree=None``, ``path_kicks=None``, ``path_objective=None`` mean, beyond this many support
#: nodes (with ``plan`` leaves): no tree (the decision is the first node of the root's planned
#: order), :data:`PATH_KICKS` kicks of the root's order kept by its sampled closed-loop
#: ("skip") cost. Measured (paired, ``formulations/anytime.md`` §4.5) on TPP-100 (86 support),
#: 30 x 3 (90) and TPP-250 (155): cheaper than the tree with length-kept (or no) kicks; on
#: TPP-50 (48, no tour below :data:`TOUR_SUPPORT`) and 12 x 3 (36) the tree stays.
FOLLOW_SUPPORT = 60

#: Double-bridge kicks of the iterated local search that re-optimises the root's starting
#: order as an open path (:func:`~sh_opt.policies._order_kernels.kick_path`): about 0.2 s CPU
#: at 155 candidates, 35 ms at 86.
PATH_KICKS = 200

#: ``max_support=None``: a batch runs ``mcts`` up to this many support nodes (rollout's
#: :data:`~sh_opt.policies.rollout.EXPENSIVE_SUPPORT`, 120, skipped the 155-support TPP-250
#: hunt). Measured there under the bench lock: 0.1-0.2 s per decision with its default 100
#: simulations (``formulations/results/anytime-mcts.md``); nothing beyond 155 was measured.
MAX_SUPPORT = 200

#: The root's decision: the open action of least ``Q`` (``"q"``, default) or of most visits
#: (``"visits"``, ties by least ``Q``).
DECISIONS = ("q", "visits")


class _Action:
    """A chance node: a move to ``a``; its outcomes exact (``outcomes``) or sampled."""

    __slots__ = ("a", "cost", "outcomes", "n", "q", "sampler", "psum")

    def __init__(self, a: int, cost: float, outcomes: list, sampler: tuple | None) -> None:
        self.a = a
        self.cost = cost
        self.outcomes = outcomes  # [(p, child _Node or None if done)]
        self.sampler = sampler  # None (exact) or (certain mask, objects, their probabilities)
        self.psum = 0.0  # sampled: total probability of the distinct outcomes drawn so far
        self.n = 0
        self.q = math.inf


class _Node:
    __slots__ = ("belief", "plan", "order", "actions", "n", "value")

    def __init__(self, belief: Belief, value: float, plan: np.ndarray | None) -> None:
        self.belief = belief
        self.plan = plan  # the leaf's planned order (estimator "plan"), else None
        self.order: list[int] | None = None  # widening order, built at the first expansion
        self.actions: list[_Action] = []
        self.n = 0
        self.value = value


@register
class MCTS(Policy):
    """UCT with Bellman backups and progressive widening on the exact belief.

    Parameters
    ----------
    n_simulations
        Simulations per decision (the budget when ``time_budget_s`` is ``None``).
    time_budget_s
        Wall time per decision instead (then not deterministic; at least one simulation).
    rollout
        Registry name of the deterministic policy whose cost-to-go values new nodes.
    rollout_params
        Its settings (``None``: ``{"exact_max_nodes": 8}`` for ``salesman-replan``).
    estimator
        How a new node is valued: ``"plan"`` (the parent's planned order, scored open loop,
        :class:`~sh_opt.policies._mcts_plan.PlanLeaf`; cheapest), or the rollout policy's
        cost-to-go by ``"open-loop"``, ``"exact"``, ``"sample"``, ``"auto"`` or ``"path"``
        (see :class:`~sh_opt.policies._lookahead.CostToGo`). ``None`` (default): by size,
        ``open-loop`` up to :data:`PLAN_SUPPORT` (30) support nodes, ``plan`` beyond.
    root_passes
        ``plan`` only: scans of the search improving the root's order on its open-loop
        cost (``None``: :data:`~sh_opt.policies._mcts_plan.OPT_SCANS` for ``"opt"``; for
        ``"insertion"`` 2 when the root has at most
        :data:`~sh_opt.policies._mcts_plan.PASSES_MAX_CANDIDATES` candidates, else 0).
    root_search
        ``plan`` only: how the root's order is improved. ``"insertion"`` (default): insertion
        moves on its open-loop cost (``root_passes`` scans); ``"opt"``: 2-opt and or-opt
        moves with neighbour lists until none gains
        (:func:`~sh_opt.policies._order_kernels.improve_order`); ``"skip"``: insertion and
        2-opt moves on the order's sampled closed-loop cost (nodes that can show nothing
        skipped, :mod:`~sh_opt.policies._order_skip`), from an a-priori order improved
        once in ``prepare``, leaves valued the same way; ``"apriori"``: that a-priori order
        seeds the root, then as ``"insertion"``. Measured (``formulations/anytime.md``
        §4.1): none of the three alternatives beat the default on the TPP-derived hunts.
    tour
        ``plan`` only: start every root's order from the ``salesman`` policy's tour through
        all support nodes (computed once in ``prepare``: OR-Tools with a solution limit, about
        1.6 s at 100 nodes and 9 s at 250) restricted to the candidates, instead of the base's
        path. ``None`` (default): beyond :data:`TOUR_SUPPORT` (60) support nodes.
    max_outcomes
        A move whose outcomes number at most this is a chance node with all its outcomes and
        their exact probabilities; beyond (many objects that may be seen at one node, as on
        TPP-derived hunts: up to 2^17 outcomes) its outcomes are drawn, a new one while fewer
        than ``ceil(widening * n ** widening_exponent)`` are known, and its value is the
        self-normalised mean over the distinct outcomes drawn.
    exact_max_arrangements, n_samples
        Settings of the ``auto``/``sample`` estimators.
    exploration
        The UCB constant ``c`` (relative to the node's value).
    widening, widening_exponent
        Progressive widening: ``ceil(widening * N ** widening_exponent)`` open actions.
    reuse
        Keep the subtree of the reached belief between decisions (not deterministic).
    seed
        Seed of the search streams (combined with the belief key).
    max_support
        Support size beyond which a batch skips the policy as too slow (``None``:
        :data:`MAX_SUPPORT`, 200); it still runs when asked for directly through
        ``simulate``, ``evaluate`` or a session.
    endgame_support, endgame_objects, endgame_policy, endgame_params
        End-game (off with ``endgame_support=0``, the default): at a belief with at most
        ``endgame_support`` candidates whose residual hunt
        (:func:`~sh_opt.policies._endgame.residual_instance`) has at most ``endgame_objects``
        objects, decide with ``endgame_policy`` (``table-rollout``) prepared on the residual
        hunt (:class:`~sh_opt.policies._endgame.EndGame`). Measured: no gain on TPP-100
        (``formulations/anytime.md`` §4.3).
    leaf_repair
        ``plan`` only: a node reached off its parent's first node gets the best of its
        inherited order and the order's front moves up to this position
        (:func:`~sh_opt.policies._mcts_kernels.repair_cost`; 0, default: none). Measured no
        better (§4.3).
    decision
        ``"q"`` (default): the open root action of least ``Q``; ``"visits"``: of most visits.
    path_moves, path_kicks, path_objective
        ``plan`` only: re-optimise each root's starting order (the tour restricted to the
        candidates, or the base's path) as an open path from the robot's node before the
        order search: ``path_kicks`` double-bridge kicks of an iterated local search, each
        followed by 2-opt / or-opt moves (at most ``path_moves`` per local search; 0:
        :data:`~sh_opt.policies._mcts_plan.PATH_MAX_MOVES`), the kicks drawn from the root's
        key (deterministic); ``path_kicks=0`` with ``path_moves > 0``: the local search only.
        A kicked path is kept when shorter (``path_objective="length"``) or when its sampled
        closed-loop cost is lower (``"skip"``, on ``path_samples`` arrangements from the key,
        ``None``: :data:`~sh_opt.policies._mcts_plan.PATH_SKIP_SAMPLES`, 128; then
        ``path_polish`` scans of skip-cost moves, 0 by default). ``path_kicks=None``
        (default): :data:`PATH_KICKS` (200) beyond :data:`FOLLOW_SUPPORT` (60) support nodes
        (and beyond :data:`KICK_SUPPORT`), else 0; ``path_objective=None`` (default):
        ``"skip"`` beyond :data:`FOLLOW_SUPPORT`, else ``"length"`` (measured:
        ``formulations/anytime.md`` §4.4-4.5).
    tree
        Search the tree (``True``) or decide by the first node of the root's planned order
        (``False``: what one simulation decides; without a plan, the rollout policy's
        choice). ``None`` (default): no tree beyond :data:`FOLLOW_SUPPORT` (60) support nodes
        (``plan`` leaves), where it measured cheaper without (§4.5), the tree up to it.
        Without the tree ``n_simulations``, ``time_budget_s`` and ``reuse`` have nothing to
        do (the decision is a function of the belief key either way).
    tour_kicks
        With the tour: improve the ``salesman`` tour once in ``prepare`` by this many kicks of
        the same iterated local search (0, default: as OR-Tools returns it).
    root_rollout, rollout_samples
        ``plan`` only: check the tree's decision closed loop: the ``root_rollout`` best root
        actions and the plan's first node, scored by the sampled closed-loop cost of "go
        there, then the rest of the order re-optimised, skipping useless nodes" on
        ``rollout_samples`` arrangements (:class:`~sh_opt.policies._mcts_rollout.
        RootRollout`; 0, default: off). Measured no better (§4.4).
    root_replan, replan_samples, replan_params
        Without the tree only (``plan`` leaves): a one-step rollout of a closed-loop,
        re-planning base over the ``root_replan`` best first nodes (the plan's first node
        and the best others near the front of the plan or the robot, by skip cost), scored
        on ``replan_samples`` arrangements from the key
        (:class:`~sh_opt.policies._mcts_replan.RootReplan`, ``replan_params`` its other
        settings; 0, default: off). Measured in
        ``formulations/anytime.md`` §4.6.
    """

    name = "mcts"
    expensive: ClassVar[bool] = True

    def __init__(self, n_simulations: int = 200, time_budget_s: float | None = None,
                 rollout: str = "salesman-replan", rollout_params: dict | None = None,
                 estimator: str | None = None, exact_max_arrangements: int = 64,
                 n_samples: int = 8, exploration: float = 0.3, widening: float = 2.0,
                 widening_exponent: float = 0.5, reuse: bool = False, seed: int = 0,
                 max_support: int | None = None, root_passes: int | None = None,
                 tour: bool | None = None, max_outcomes: int = 16,
                 root_search: str = "insertion", endgame_support: int = 0,
                 endgame_objects: int = ENDGAME_OBJECTS,
                 endgame_policy: str = "table-rollout",
                 endgame_params: dict | None = None, leaf_repair: int = 0,
                 decision: str = "q", path_moves: int = 0, path_kicks: int | None = None,
                 root_rollout: int = 0, rollout_samples: int = ROLLOUT_SAMPLES,
                 tour_kicks: int = 0, path_objective: str | None = None,
                 path_samples: int | None = None, path_polish: int = 0,
                 tree: bool | None = None, root_replan: int = 0,
                 replan_samples: int = REPLAN_SAMPLES,
                 replan_params: dict | None = None) -> None:
        if not (isinstance(n_simulations, int) and n_simulations >= 1):
            raise ValueError(f"n_simulations={n_simulations!r} not understood; expected >= 1")
        if time_budget_s is not None and not time_budget_s > 0:
            raise ValueError(f"time_budget_s={time_budget_s!r} not understood; expected > 0")
        if estimator is not None and estimator not in MCTS_ESTIMATORS:
            raise ValueError(f"estimator={estimator!r} not understood; expected one of "
                             f"{', '.join(MCTS_ESTIMATORS)}")
        check_settings("exact" if estimator in (None, "plan") else estimator, seed, max_support)
        if root_passes is not None and not (isinstance(root_passes, int) and root_passes >= 0):
            raise ValueError(f"root_passes={root_passes!r} not understood; expected >= 0")
        if root_search not in ROOT_SEARCHES:
            raise ValueError(f"root_search={root_search!r} not understood; expected one of "
                             f"{', '.join(ROOT_SEARCHES)}")
        if not (isinstance(max_outcomes, int) and max_outcomes >= 1):
            raise ValueError(f"max_outcomes={max_outcomes!r} not understood; expected >= 1")
        if not exploration >= 0:
            raise ValueError(f"exploration={exploration!r} not understood; expected >= 0")
        if not (widening > 0 and 0 <= widening_exponent <= 1):
            raise ValueError(f"widening={widening!r}, widening_exponent={widening_exponent!r}"
                             " not understood; expected widening > 0, exponent in [0, 1]")
        if not (isinstance(endgame_support, int) and endgame_support >= 0):
            raise ValueError(f"endgame_support={endgame_support!r} not understood; "
                             "expected >= 0")
        if not (isinstance(endgame_objects, int) and endgame_objects >= 1):
            raise ValueError(f"endgame_objects={endgame_objects!r} not understood; "
                             "expected >= 1")
        if not (isinstance(leaf_repair, int) and leaf_repair >= 0):
            raise ValueError(f"leaf_repair={leaf_repair!r} not understood; expected >= 0")
        self.leaf_repair = leaf_repair
        if not (isinstance(path_moves, int) and path_moves >= 0):
            raise ValueError(f"path_moves={path_moves!r} not understood; expected >= 0")
        self.path_moves = path_moves
        if path_kicks is not None and not (isinstance(path_kicks, int) and path_kicks >= 0):
            raise ValueError(f"path_kicks={path_kicks!r} not understood; expected >= 0")
        self.path_kicks = path_kicks
        if not (isinstance(root_rollout, int) and root_rollout >= 0):
            raise ValueError(f"root_rollout={root_rollout!r} not understood; expected >= 0")
        if not (isinstance(rollout_samples, int) and rollout_samples >= 1):
            raise ValueError(f"rollout_samples={rollout_samples!r} not understood; "
                             "expected >= 1")
        self.root_rollout = root_rollout
        if not (isinstance(tour_kicks, int) and tour_kicks >= 0):
            raise ValueError(f"tour_kicks={tour_kicks!r} not understood; expected >= 0")
        self.tour_kicks = tour_kicks
        if path_objective is not None and path_objective not in PATH_OBJECTIVES:
            raise ValueError(f"path_objective={path_objective!r} not understood; expected one "
                             f"of {', '.join(PATH_OBJECTIVES)}")
        self.path_objective = path_objective
        if path_samples is not None and not (isinstance(path_samples, int) and path_samples >= 1):
            raise ValueError(f"path_samples={path_samples!r} not understood; expected >= 1")
        self.path_samples = path_samples
        if not (isinstance(path_polish, int) and path_polish >= 0):
            raise ValueError(f"path_polish={path_polish!r} not understood; expected >= 0")
        self.path_polish = path_polish
        if tree is not None and not isinstance(tree, bool):
            raise ValueError(f"tree={tree!r} not understood; expected True, False or None")
        self.tree = tree
        if not (isinstance(root_replan, int) and root_replan >= 0):
            raise ValueError(f"root_replan={root_replan!r} not understood; expected >= 0")
        if not (isinstance(replan_samples, int) and replan_samples >= 1):
            raise ValueError(f"replan_samples={replan_samples!r} not understood; "
                             "expected >= 1")
        self.root_replan = root_replan
        self.replan_samples = replan_samples
        unknown = sorted(set(replan_params or {}) - {"moves", "start_moves", "nearest"})
        if unknown:
            raise ValueError(f"replan_params={replan_params!r} not understood: unknown "
                             f"{', '.join(unknown)}; expected moves, start_moves, nearest")
        self.replan_params = None if replan_params is None else dict(replan_params)
        self.rollout_samples = rollout_samples
        if decision not in DECISIONS:
            raise ValueError(f"decision={decision!r} not understood; expected one of "
                             f"{', '.join(DECISIONS)}")
        self.decision = decision
        self.endgame_support = endgame_support
        self.endgame_objects = endgame_objects
        self.endgame_policy = endgame_policy
        self.endgame_params = None if endgame_params is None else dict(endgame_params)
        self.max_support = MAX_SUPPORT if max_support is None else max_support
        self.n_simulations = n_simulations
        self.time_budget_s = time_budget_s
        self.rollout = rollout
        self.rollout_params = None if rollout_params is None else dict(rollout_params)
        self.estimator = estimator
        self.exact_max_arrangements = exact_max_arrangements
        self.n_samples = n_samples
        self.exploration = exploration
        self.widening = widening
        self.widening_exponent = widening_exponent
        self.reuse = reuse
        self.seed = seed
        self.root_passes = root_passes
        self.max_outcomes = max_outcomes
        self.tour = tour
        self.root_search = root_search

    @property
    def deterministic(self) -> bool:  # type: ignore[override]
        """A function of the belief key: simulation budget and no tree reuse."""
        return self.time_budget_s is None and not self.reuse

    # ------------------------------------------------------------------ lifecycle
    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        base = get(self.rollout, **base_settings(self.rollout, self.rollout_params))
        check_base(self.name, base)
        base.prepare(instance)
        self.ctg_ = CostToGo(instance, base, self.exact_max_arrangements)
        support = len(instance.support - {instance.start})
        self.estimator_ = self.estimator or ("open-loop" if support <= PLAN_SUPPORT else "plan")
        follow = support > FOLLOW_SUPPORT and self.estimator_ == "plan"
        self.leaf_ = None
        if self.estimator_ == "plan":
            path = None
            if self.tour or (self.tour is None and support > TOUR_SUPPORT):
                sales = get("salesman")
                sales.prepare(instance)
                path = np.asarray(sales.path_.order, dtype=np.int64)
                if self.tour_kicks:
                    path = improved_tour(instance, path, self.tour_kicks, self.seed)
            kicks = self.path_kicks
            if kicks is None:
                kicks = PATH_KICKS if support > KICK_SUPPORT or follow else 0
            objective = self.path_objective or ("skip" if follow else "length")
            self.leaf_ = PlanLeaf(instance, base, self.root_passes, path, self.root_search,
                                  self.seed, self.leaf_repair, self.path_moves, kicks,
                                  objective, self.path_samples or 0, self.path_polish)
        self.tree_on_ = not follow if self.tree is None else self.tree
        self.check_ = None
        if self.root_rollout:
            if self.leaf_ is None:
                raise PolicyError(f"mcts: root_rollout needs the 'plan' leaf; the estimator "
                                  f"here is {self.estimator_!r}")
            self.check_ = RootRollout(instance, self.root_rollout, self.rollout_samples,
                                      self.seed)
        self.replan_ = None
        if self.root_replan:
            if self.leaf_ is None or self.tree_on_:
                raise PolicyError("mcts: root_replan needs the 'plan' leaf and no tree "
                                  f"(estimator {self.estimator_!r}, tree {self.tree_on_})")
            self.replan_ = RootReplan(instance, self.root_replan, self.replan_samples,
                                      self.seed, **(self.replan_params or {}))
        self.tree_: dict[tuple[int, int, int], _Node] = {}
        self.rng_ = rng if rng is not None else np.random.default_rng(self.seed)
        self.stats_ = {"decisions": 0, "simulations": 0, "reused_nodes": 0,
                       "exact_chance_nodes": 0, "sampled_chance_nodes": 0}
        self.decisions_: dict[tuple[int, int, int], int] = {}
        self.endgame_ = (EndGame(self.endgame_policy, self.endgame_params,
                                 self.endgame_support, self.endgame_objects)
                         if self.endgame_support else None)

    # ------------------------------------------------------------------ search
    def _node(self, belief: Belief, u: np.ndarray | None,
              parent_plan: np.ndarray | None) -> _Node | None:
        """The tree node of ``belief`` (created and valued if new); ``None`` when done."""
        if belief.done:
            return None
        node = self.tree_.get(belief.key)
        if node is None:
            if self.leaf_ is None:
                node = _Node(belief, self.ctg_.value(belief, self.estimator_, u), None)
            else:
                value, plan = (self.leaf_.root(belief) if parent_plan is None
                               else self.leaf_.child(belief, parent_plan))
                node = _Node(belief, value, plan)
            self.tree_[belief.key] = node
        return node

    def _order(self, node: _Node) -> list[int]:
        """Widening order: the base's choice (the plan's first node), then cost over p_any."""
        if node.order is None:
            b = node.belief
            cand = b.candidates
            first = (int(node.plan[0]) if node.plan is not None and len(node.plan)
                     else self.ctg_.decide(b))
            cost = b.instance.cost[b.node, cand]
            p = b.p_any[cand]
            with np.errstate(divide="ignore"):
                score = np.where(p > 0, cost / np.where(p > 0, p, 1.0), np.inf)
            node.order = [first] + [int(cand[i]) for i in np.lexsort((cand, cost, score))
                                    if int(cand[i]) != first]
        return node.order

    def _open(self, node: _Node, u: np.ndarray | None,
              rng: np.random.Generator) -> _Action:
        """Open the next action of ``node``: all its outcomes, or one drawn when many."""
        b = node.belief
        a = self._order(node)[len(node.actions)]
        q = b.outcome_probs(a)
        unc = [int(k) for k in np.flatnonzero((q > 0) & (q < 1.0))
               if _has_alive_elsewhere(b, int(k), a)]
        cost = float(b.instance.cost[b.node, a])
        if len(unc) < 60 and 1 << len(unc) <= self.max_outcomes:
            outs = [(p, self._node(b.observe_mask(a, m), u, node.plan))
                    for p, m in outcome_distribution(b, a)]
            act = _Action(a, cost, outs, None)
            self.stats_["exact_chance_nodes"] += 1
        else:
            certain = 0
            for k in np.flatnonzero(q > 0).tolist():
                if k not in unc:
                    certain |= 1 << k
            act = _Action(a, cost, [], (certain, np.array(unc, dtype=np.int64), q[unc]))
            self._draw(node, act, u, rng)
            self.stats_["sampled_chance_nodes"] += 1
        node.actions.append(act)
        return act

    def _draw(self, node: _Node, act: _Action, u: np.ndarray | None,
              rng: np.random.Generator) -> tuple[bool, _Node | None]:
        """Draw an outcome of a sampled chance node: (whether it is new, its child)."""
        certain, objs, probs = act.sampler
        seen = rng.random(len(objs)) < probs
        m = certain
        for k in objs[seen].tolist():
            m |= 1 << k
        p = float(np.prod(np.where(seen, probs, 1.0 - probs)))
        for _, child, mask in act.outcomes:
            if mask == m:
                return False, child
        b = node.belief
        child = self._node(b.observe_mask(act.a, m), u, node.plan)
        act.outcomes.append((p, child, m))
        act.psum += p
        return True, child

    @staticmethod
    def _backup(act: _Action) -> None:
        if act.sampler is None:
            act.q = act.cost + sum(p * (0.0 if c is None else c.value) for p, c in act.outcomes)
        else:  # self-normalised over the distinct outcomes drawn so far
            act.q = act.cost + sum(p * (0.0 if c is None else c.value)
                                   for p, c, _ in act.outcomes) / act.psum

    def _simulate(self, root: _Node, rng: np.random.Generator, u: np.ndarray | None) -> None:
        path: list[tuple[_Node, _Action]] = []
        node: _Node | None = root
        while node is not None:
            allowed = math.ceil(self.widening * max(node.n, 1) ** self.widening_exponent)
            if len(node.actions) < min(allowed, len(self._order(node))):
                path.append((node, self._open(node, u, rng)))
                break
            act = self._select(node)
            path.append((node, act))
            if act.sampler is None:
                r = rng.random()
                nxt = None
                for p, child in act.outcomes:
                    r -= p
                    nxt = child
                    if r < 0:
                        break
            else:
                room = math.ceil(self.widening * max(act.n, 1) ** self.widening_exponent)
                if len(act.outcomes) < room:
                    new, nxt = self._draw(node, act, u, rng)
                    if new:
                        break
                else:  # descend into a drawn outcome, in proportion to its probability
                    r = rng.random() * act.psum
                    nxt = None
                    for p, child, _ in act.outcomes:
                        r -= p
                        nxt = child
                        if r < 0:
                            break
            node = nxt
        for nd, act in reversed(path):
            self._backup(act)
            act.n += 1
            nd.n += 1
            nd.value = min(a.q for a in nd.actions)

    def _select(self, node: _Node) -> _Action:
        log_n = math.log(max(node.n, 1))
        scale = self.exploration * max(node.value, 1e-12)
        best, best_s = node.actions[0], math.inf
        for act in node.actions:
            s = act.q - scale * math.sqrt(log_n / act.n) if act.n else -math.inf
            if s < best_s:
                best, best_s = act, s
        return best

    def search(self, belief: Belief) -> _Node:
        """Run the search from ``belief``; the root node with its open actions.

        A time budget counts from the call (the root's own valuation and the subtree kept
        included); the last simulation started before the deadline finishes.
        """
        start = time.perf_counter()
        prepared(self, belief)
        if belief.done:
            raise PolicyError("the hunt is over: nothing to search")
        if self.reuse and belief.key in self.tree_:
            self._keep_subtree(belief.key)
        else:
            self.tree_ = {}
        if self.deterministic:
            rng = key_stream(self.seed, belief.key)
        else:
            rng = self.rng_
        u = None
        if self.estimator_ in ("auto", "sample"):
            u = key_stream(self.seed, belief.key, salt=1).random(
                (self.n_samples, self.instance_.n_objects))
        if self.leaf_ is not None:
            self.leaf_.begin(belief)
        root = self._node(belief, u, None)
        if self.time_budget_s is None:
            for _ in range(self.n_simulations):
                self._simulate(root, rng, u)
            self.stats_["simulations"] += self.n_simulations
        else:
            end = start + self.time_budget_s
            while True:
                self._simulate(root, rng, u)
                self.stats_["simulations"] += 1
                if time.perf_counter() >= end:
                    break
        self.stats_["decisions"] += 1
        return root

    def _keep_subtree(self, key: tuple[int, int, int]) -> None:
        keep: dict[tuple[int, int, int], _Node] = {}
        stack = [self.tree_[key]]
        while stack:
            nd = stack.pop()
            k = nd.belief.key
            if k in keep:
                continue
            keep[k] = nd
            for act in nd.actions:
                stack.extend(o[1] for o in act.outcomes if o[1] is not None)
        self.stats_["reused_nodes"] += len(keep)
        self.tree_ = keep

    def choose(self, belief: Belief) -> int:
        if self.deterministic:  # a function of the key: decide each key once
            prepared(self, belief)
            hit = self.decisions_.get(belief.key)
            if hit is None:
                if len(self.decisions_) >= MEMO_LIMIT:
                    self.decisions_.clear()
                hit = self.decisions_[belief.key] = self._decide(belief)
            return hit
        return self._decide(belief)

    def _decide(self, belief: Belief) -> int:
        if self.endgame_ is not None:
            a = self.endgame_.choose(belief)
            if a is not None:
                return a
        if not self.tree_on_:
            return self._follow(belief)
        root = self.search(belief)
        acts = root.actions
        cand = np.array([a.a for a in acts], dtype=np.int64)
        order = np.argsort(cand, kind="stable")
        q = np.array([a.q for a in acts])[order]
        n = np.array([-a.n for a in acts], dtype=float)[order]
        cand = cand[order]
        travel = belief.instance.cost[belief.node, cand]
        keys = (n, q, travel) if self.decision == "visits" else (q, n, travel)
        choice = select(cand, *keys)
        if self.check_ is None or root.plan is None or not len(root.plan):
            return choice
        ranked = [choice] + [int(cand[i]) for i in np.lexsort((cand, *reversed(keys)))
                             if int(cand[i]) != choice]
        return self.check_.choose(belief, root.plan, ranked)

    def _follow(self, belief: Belief) -> int:
        """No tree: the first node of the root's planned order (the decision of one
        simulation, which opens that action only), else the rollout policy's choice;
        ``root_rollout`` has nothing to check here (its proposals are the tree's)."""
        prepared(self, belief)
        if belief.done:
            raise PolicyError("the hunt is over: nothing to search")
        self.stats_["decisions"] += 1
        if self.leaf_ is None:
            return int(self.ctg_.decide(belief))
        self.leaf_.begin(belief)
        plan = self.leaf_.root(belief)[1]
        if not len(plan):
            return int(self.ctg_.decide(belief))
        if self.replan_ is not None:
            return self.replan_.choose(belief, plan)
        return int(plan[0])

    def info(self) -> dict[str, Any]:
        stats = getattr(self, "stats_", None)
        if stats is None:
            return {}
        out: dict[str, Any] = {
            "method": "UCT with Bellman backups on the exact belief",
            "budget": ("no tree: the first node of the root's planned order"
                       if not self.tree_on_
                       else f"{self.time_budget_s} s per decision" if self.time_budget_s
                       else f"{self.n_simulations} simulations per decision"),
            **stats, "tree_nodes": len(self.tree_),
            "estimates": (dict(self.ctg_.counts) if self.leaf_ is None
                          else {"plan": self.leaf_.count}),
        }
        if self.endgame_ is not None:
            out["endgame"] = self.endgame_.info()
        if self.replan_ is not None:
            out["root_replan"] = {"checked": self.replan_.checked,
                                  "overruled": self.replan_.overruled}
        if self.check_ is not None:
            out["root_rollout"] = {"checked": self.check_.checked,
                                   "overruled": self.check_.overruled}
        slow = too_slow(self, self.instance_)
        if slow:
            out["too_slow"] = slow
        return out
