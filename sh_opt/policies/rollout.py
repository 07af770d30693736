"""``rollout``: one-step (or k-step) lookahead over the exact belief, scored by a base policy.

At a belief :math:`b` (robot at :math:`n`) every candidate node :math:`a` (pruned to the
``prune`` best by a cheap score, the base policy's own choice always kept) gets

.. math:: Q_k(b, a) = e_{n a} + \\sum_{(p, m) \\in \\mathrm{out}(b, a)} p \\, V_{k-1}(b \\oplus m),
          \\qquad V_0 = J_{\\text{base}}, \\quad V_j(b) = \\min_a Q_j(b, a),

where :math:`\\mathrm{out}(b, a)` is the exact outcome distribution of looking at :math:`a`
(:func:`sh_opt.belief.outcome_distribution`) and :math:`J_{\\text{base}}` the base policy's
cost-to-go (:class:`~sh_opt.policies._lookahead.CostToGo`: exact where the successor has at
most ``exact_max_arrangements`` live arrangements, else ``n_samples`` common-random-number
samples drawn from a stream seeded by ``seed`` and the decision's belief key, or the fast
``open-loop`` estimate). The policy goes to :math:`\\arg\\min_a Q_k(b, a)` (ties: relative
1e-9, then shorter travel, then node order), so it is a deterministic function of the belief
key and ``sh_opt.evaluate`` scores it exactly.

Cost improvement: with ``estimator="exact"`` the rollout is never worse than its base policy
in expectation, from every belief (the argument, and what it needs, is in
``formulations/anytime.md``; ``tests/policies/test_anytime_rollout.py`` checks it on random
instances).
The lookahead models direct moves; under ``walk`` the policy still runs (re-deciding at every
node), without the guarantee.
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from ..belief import Belief, outcome_distribution
from ..instance import Instance
from ._lookahead import ESTIMATORS, MEMO_LIMIT, CostToGo, base_settings, key_stream, prepared
from .base import Policy, get, register, select

__all__ = ["Rollout", "too_slow", "check_settings"]

#: Support size beyond which ``rollout``/``mcts`` with their defaults take more than about
#: a second per decision here, so a batch over ``all`` may skip them (see :func:`too_slow`).
EXPENSIVE_SUPPORT = 120


def too_slow(policy: Policy, instance: Instance) -> str | None:
    """Why ``policy`` is too slow for ``instance`` with its settings, or ``None``.

    The rule is the support size (:data:`EXPENSIVE_SUPPORT`); a batch runner that honours
    ``Policy.expensive`` calls this to decide whether to skip.
    """
    m = len(instance.support - {instance.start})
    limit = getattr(policy, "max_support", None) or EXPENSIVE_SUPPORT
    if m > limit:
        return (f"{m} support nodes exceed {limit}: about a second or more per decision for "
                f"policy {policy.name!r}")
    return None


def check_settings(estimator: str, seed: int, max_support: int | None) -> None:
    """The settings ``rollout`` and ``mcts`` share: the cost-to-go estimator, the seed of the
    per-decision streams and the support size beyond which a batch skips the policy.

    Raises
    ------
    ValueError
        Naming the setting and the value.
    """
    if estimator not in ESTIMATORS:
        raise ValueError(f"estimator={estimator!r} not understood; expected one of "
                         f"{', '.join(ESTIMATORS)}")
    if not (isinstance(seed, int) and seed >= 0):
        raise ValueError(f"seed={seed!r} not understood; expected an integer >= 0")
    if max_support is not None and not (isinstance(max_support, int) and max_support >= 1):
        raise ValueError(f"max_support={max_support!r} not understood; expected >= 1")


def check_base(name: str, base: Policy) -> None:
    """Refuse a base/rollout policy that is clairvoyant or not deterministic."""
    if base.clairvoyant or not base.deterministic:
        raise ValueError(f"{name}: base policy {base.name!r} must be deterministic and not "
                         "clairvoyant (its cost-to-go must be a function of the belief)")


def candidate_set(belief: Belief, keep: int, prune: int | None) -> np.ndarray:
    """The candidates scored by the lookahead: all, or the ``prune`` best by a cheap score.

    The cheap score is travel cost over ``p_any`` (the paper's prob-prox, inverted); the
    base policy's choice ``keep`` and the nearest candidate are always kept. Node order.
    """
    cand = belief.candidates
    if prune is None or len(cand) <= prune:
        return cand
    cost = belief.instance.cost[belief.node, cand]
    p = belief.p_any[cand]
    with np.errstate(divide="ignore"):
        score = np.where(p > 0, cost / np.where(p > 0, p, 1.0), np.inf)
    order = np.lexsort((cand, cost, score))
    chosen = {int(cand[i]) for i in order[:prune]}
    chosen.add(int(keep))
    chosen.add(int(cand[np.lexsort((cand, cost))[0]]))
    return np.array(sorted(chosen), dtype=np.int64)


@register
class Rollout(Policy):
    """One-step (k-step) lookahead on the exact belief with a base policy's cost-to-go.

    Parameters
    ----------
    base
        Registry name of a deterministic base policy (default ``salesman-replan``).
    base_params
        Settings of the base policy (``None``: ``{"exact_max_nodes": 8}`` for
        ``salesman-replan``, see :data:`~sh_opt.policies._lookahead.DEFAULT_BASE_SETTINGS`).
    depth
        Lookahead depth ``k`` (1: one step, the classical rollout).
    prune
        Score only this many candidates per lookahead state (``None``: all).
    estimator
        ``"auto"`` (exact where small, else samples), ``"exact"``, ``"sample"`` or
        ``"open-loop"`` (fast estimate; needs a base with ``plan``, e.g. ``salesman-replan``).
    exact_max_arrangements
        ``auto`` is exact when a successor has at most this many live arrangements.
    n_samples
        Common-random-number samples per decision for the sampled estimate.
    seed
        Seed of the per-decision sample streams (combined with the belief key).
    max_support
        Support size beyond which a batch skips the policy as too slow (``None``:
        :data:`sh_opt.policies.rollout.EXPENSIVE_SUPPORT`, 120); it still runs when asked
        for directly through ``simulate``, ``evaluate`` or a session.
    """

    name = "rollout"
    expensive: ClassVar[bool] = True

    def __init__(self, base: str = "salesman-replan", base_params: dict | None = None,
                 depth: int = 1, prune: int | None = None, estimator: str = "auto",
                 exact_max_arrangements: int = 64, n_samples: int = 16, seed: int = 0,
                 max_support: int | None = None) -> None:
        check_settings(estimator, seed, max_support)
        if not (isinstance(depth, int) and depth >= 1):
            raise ValueError(f"depth={depth!r} not understood; expected an integer >= 1")
        if prune is not None and not (isinstance(prune, int) and prune >= 1):
            raise ValueError(f"prune={prune!r} not understood; expected None or >= 1")
        if not (isinstance(n_samples, int) and n_samples >= 1):
            raise ValueError(f"n_samples={n_samples!r} not understood; expected >= 1")
        self.max_support = max_support
        self.base = base
        self.base_params = None if base_params is None else dict(base_params)
        self.depth = depth
        self.prune = prune
        self.estimator = estimator
        self.exact_max_arrangements = exact_max_arrangements
        self.n_samples = n_samples
        self.seed = seed

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        base = get(self.base, **base_settings(self.base, self.base_params))
        check_base(self.name, base)
        base.prepare(instance)
        self.base_ = base
        self.ctg_ = CostToGo(instance, base, self.exact_max_arrangements)
        self.decisions_: dict[tuple[int, int, int], int] = {}

    def q_values(self, belief: Belief) -> tuple[np.ndarray, np.ndarray]:
        """The scored candidates and their lookahead values :math:`Q_k(b, a)`."""
        ctg = prepared(self, belief)
        u = None
        if self.estimator in ("auto", "sample"):
            u = key_stream(self.seed, belief.key).random((self.n_samples,
                                                          self.instance_.n_objects))
        cand = candidate_set(belief, ctg.decide(belief), self.prune)
        q = np.array([self._q(ctg, belief, int(a), self.depth, u) for a in cand])
        return cand, q

    def _q(self, ctg: CostToGo, belief: Belief, a: int, depth: int,
           u: np.ndarray | None) -> float:
        total = 0.0
        for p, m in outcome_distribution(belief, a):
            nxt = belief.observe_mask(a, m)
            if depth <= 1 or nxt.done:
                v = ctg.value(nxt, self.estimator, u)
            else:
                cand = candidate_set(nxt, ctg.decide(nxt), self.prune)
                v = min(self._q(ctg, nxt, int(b), depth - 1, u) for b in cand)
            total += p * v
        return float(belief.instance.cost[belief.node, a]) + total

    def choose(self, belief: Belief) -> int:
        prepared(self, belief)
        hit = self.decisions_.get(belief.key)  # a function of the key: decide each key once
        if hit is None:
            if len(self.decisions_) >= MEMO_LIMIT:
                self.decisions_.clear()
            cand, q = self.q_values(belief)
            hit = self.decisions_[belief.key] = select(cand, q,
                                                       belief.instance.cost[belief.node, cand])
        return hit

    def info(self) -> dict[str, Any]:
        ctg = getattr(self, "ctg_", None)
        if ctg is None:
            return {}
        out: dict[str, Any] = {"method": f"{self.depth}-step rollout of {self.base!r}",
                               "estimates": dict(ctg.counts)}
        slow = too_slow(self, self.instance_)
        if slow:
            out["too_slow"] = slow
        return out
