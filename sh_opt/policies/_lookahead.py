"""Shared machinery of ``rollout`` and ``mcts``: a base policy's cost-to-go from a belief.

:class:`CostToGo` scores a belief ``b`` by the expected cost of finishing the hunt with a
deterministic base policy from ``b`` (direct moves), in one of three ways:

``exact``
    the recursion :math:`J(b) = e_{n, \\pi(b)} + \\sum_{(p, m)} p \\, J(b \\oplus m)` over the
    exact outcome distribution (:func:`sh_opt.belief.outcome_distribution`), memoised on
    ``belief.key`` for the whole prepared instance (``J`` is a function of the key);
``sample``
    the mean cost of the base policy over ``n`` arrangements drawn from ``b``'s posterior by
    inverse CDF from a matrix of uniforms ``U`` (``n`` rows, one column per object) that the
    caller draws once per decision: every successor of that decision meets the *same* ``U``
    (common random numbers), so differences between candidates are not sampling noise;
``path``
    the expected cost of visiting the base policy's planned path (``plan(belief)``, e.g.
    ``salesman-replan``) open loop until every object is found (compiled; an estimate, not a
    policy's cost: the path is not re-planned on what is seen);
``open-loop``
    the same, after insertion moves that lower that expected cost (a heuristic value of the
    best open-loop order, the objective of ``bayes-open-loop``).

Base decisions are memoised on ``belief.key`` (a deterministic base's choice is a function of
it). No Bayes' rule here: every posterior comes from :class:`~sh_opt.belief.Belief`.
"""

from __future__ import annotations

import numpy as np

from ..belief import Belief, outcome_distribution
from ..errors import PolicyError
from ..instance import Instance
from .base import Policy
from .replan import same_instance

__all__ = ["CostToGo", "key_stream", "n_live_arrangements", "base_settings", "ESTIMATORS"]

ESTIMATORS = ("auto", "exact", "sample", "open-loop", "path")

#: Settings of a base policy given by name without settings: ``salesman-replan`` plans exactly
#: only up to 8 candidates (its path just seeds the estimate; Held–Karp at 12 nodes made 80%
#: of an ``mcts`` decision's time, measured with cProfile on a 5 x 3 hunt).
DEFAULT_BASE_SETTINGS: dict[str, dict] = {"salesman-replan": {"exact_max_nodes": 8}}


def base_settings(name: str, params: dict | None) -> dict:
    """The settings a base/rollout policy is built with: ``params``, or the defaults above."""
    if params is None:
        return dict(DEFAULT_BASE_SETTINGS.get(name, {}))
    return dict(params)


#: Entries kept in each memo before it starts afresh (bounded memory on large instances).
MEMO_LIMIT = 500_000


def key_stream(seed: int, key: tuple[int, int, int], salt: int = 0) -> np.random.Generator:
    """A generator that is a function of ``seed``, a belief key and a salt only.

    The visited bitmask is split into 32-bit words (it has one bit per node, up to hundreds).
    """
    node, visited, found = key
    words = [int(seed) & 0xFFFFFFFF, int(seed) >> 32, salt, node, len(bin(visited))]
    for v in (visited, found):
        while True:
            words.append(v & 0xFFFFFFFF)
            v >>= 32
            if not v:
                break
    return np.random.default_rng(np.random.SeedSequence(words))


def n_live_arrangements(belief: Belief) -> int:
    """Number of arrangements of the unfound objects with positive posterior."""
    inst = belief.instance
    live = np.bincount(inst.tables.obj[belief.placement_posterior > 0],
                       minlength=inst.n_objects)
    out = 1
    for k in belief.unfound:
        out *= int(live[k])
    return out


class CostToGo:
    """Cost of a prepared deterministic base policy from a belief (see the module docstring).

    Parameters
    ----------
    instance
        The instance the base policy is prepared on.
    base
        The prepared base policy (``deterministic``, not clairvoyant).
    exact_max_arrangements
        ``auto`` is exact when the belief has at most this many live arrangements.
    """

    def __init__(self, instance: Instance, base: Policy, exact_max_arrangements: int) -> None:
        self.instance = instance
        self.base = base
        self.exact_max_arrangements = exact_max_arrangements
        self.cost = instance.cost
        self.decisions: dict[tuple[int, int, int], int] = {}
        self.exact_memo: dict[tuple[int, int, int], float] = {}
        self.ol_memo: dict[tuple[int, int, int, bool], float] = {}
        self.max_moves = instance.n_nodes * (instance.n_nodes + 1)
        self.counts = {"exact": 0, "sample": 0, "open-loop": 0, "path": 0}

    # ------------------------------------------------------------------ base decisions
    def decide(self, belief: Belief) -> int:
        """The base policy's target at ``belief`` (memoised)."""
        key = belief.key
        a = self.decisions.get(key)
        if a is None:
            a = int(self.base.choose(belief))
            if a == belief.node or not 0 <= a < self.instance.n_nodes:
                raise PolicyError(f"base policy {self.base.name!r} chose {a!r} at node "
                                  f"{self.instance.nodes[belief.node]!r}")
            if len(self.decisions) >= MEMO_LIMIT:
                self.decisions.clear()
            self.decisions[key] = a
        return a

    # ------------------------------------------------------------------ estimators
    def value(self, belief: Belief, estimator: str, u: np.ndarray | None) -> float:
        """Cost-to-go of ``belief`` by ``estimator`` (``auto``: exact if small, else sample)."""
        if belief.done:
            return 0.0
        if estimator == "auto":
            small = n_live_arrangements(belief) <= self.exact_max_arrangements
            estimator = "exact" if small else "sample"
        if estimator == "exact":
            self.counts["exact"] += 1
            return self.exact(belief)
        if estimator == "sample":
            if u is None:
                raise ValueError("the sample estimator needs the decision's uniforms u")
            self.counts["sample"] += 1
            return self.sampled(belief, u)
        self.counts[estimator] += 1
        return self.open_loop(belief, improve=estimator == "open-loop")

    def exact(self, belief: Belief) -> float:
        """Exact expected cost of the base policy from ``belief`` (memoised on the key)."""
        return self._exact(belief, set())

    def _exact(self, belief: Belief, active: set) -> float:
        if belief.done:
            return 0.0
        key = belief.key
        hit = self.exact_memo.get(key)
        if hit is not None:
            return hit
        if key in active:
            raise PolicyError(f"base policy {self.base.name!r} loops at node "
                              f"{self.instance.nodes[belief.node]!r}")
        a = self.decide(belief)
        active.add(key)
        total = 0.0
        for p, m in outcome_distribution(belief, a):
            total += p * self._exact(belief.observe_mask(a, m), active)
        active.discard(key)
        out = float(self.cost[belief.node, a]) + total
        if len(self.exact_memo) >= MEMO_LIMIT:
            self.exact_memo.clear()
        self.exact_memo[key] = out
        return out

    def sample_arrangements(self, belief: Belief, u: np.ndarray) -> list[dict[int, int]]:
        """Found-masks of the arrangements ``u`` maps to under ``belief``'s posterior.

        Row ``s`` of ``u`` gives each unfound object ``k`` the live placement where the
        cumulative posterior first exceeds ``u[s, k]`` (inverse CDF, placement order).
        """
        inst = self.instance
        t = inst.tables
        post = belief.placement_posterior
        rows: list[dict[int, int]] = [{} for _ in range(len(u))]
        for k in belief.unfound:
            lo = int(t.first[k])
            hi = lo + len(inst.objects[k].placements)
            cum = np.cumsum(post[lo:hi])
            if not cum[-1] > 0:
                raise PolicyError(f"object {inst.objects[k].name!r} is unfound but has no "
                                  "live placement: the belief is inconsistent")
            idx = np.searchsorted(cum, u[:, k] * cum[-1], side="right")
            idx = np.minimum(idx, hi - lo - 1)
            while True:  # a zero-probability placement at the end of the cumsum: step back
                bad = post[lo + idx] <= 0
                if not bad.any():
                    break
                idx[bad] -= 1
            bit = 1 << k
            for s, j in enumerate(idx.tolist()):
                for n in inst.objects[k].placements[j].nodes:
                    rows[s][n] = rows[s].get(n, 0) | bit
        return rows

    def sampled(self, belief: Belief, u: np.ndarray) -> float:
        """Mean cost of the base policy from ``belief`` over the arrangements of ``u``."""
        rows = self.sample_arrangements(belief, u)
        return float(np.mean([self.run(belief, fm) for fm in rows]))

    def run(self, belief: Belief, found: dict[int, int]) -> float:
        """Cost of the base policy from ``belief`` against the found-masks ``found``."""
        cost = 0.0
        b = belief
        moves = 0
        while not b.done:
            a = self.decide(b)
            cost += float(self.cost[b.node, a])
            b = b.observe_mask(a, found.get(a, 0))
            moves += 1
            if moves > self.max_moves:
                raise PolicyError(f"base policy {self.base.name!r} does not finish")
        return cost

    def open_loop(self, belief: Belief, improve: bool = True) -> float:
        """Expected cost of the base's planned path, improved open loop or not (memoised)."""
        key = (*belief.key, improve)
        hit = self.ol_memo.get(key)
        if hit is not None:
            return hit
        plan = getattr(self.base, "plan", None)
        if plan is None:
            raise PolicyError(f"estimator 'open-loop' needs a base policy with plan(belief); "
                              f"{self.base.name!r} has none")
        from . import _anytime_kernels as kern

        view = BeliefView(belief)
        order = view.positions(plan(belief))
        if improve:
            _, value = kern.improve_open_loop(order, *view.arrays(), 50)
        else:
            value = kern.open_loop_cost(order, *view.arrays())
        if len(self.ol_memo) >= MEMO_LIMIT:
            self.ol_memo.clear()
        self.ol_memo[key] = float(value)
        return float(value)


class BeliefView:
    """The arrays the compiled open-loop kernels read, for one belief.

    ``cand`` are the candidates; ``e``/``first`` the closure costs among them and from the
    robot; the live placements of each candidate in CSR form (``inc_ptr``, ``inc_pl``) with
    their object column and posterior.
    """

    def __init__(self, belief: Belief) -> None:
        inst = belief.instance
        t = inst.tables
        cand = belief.candidates
        m = len(cand)
        post = belief.placement_posterior
        live = np.flatnonzero(post > 0)
        col = np.full(inst.n_objects, -1, dtype=np.int64)
        unf = list(belief.unfound)
        col[unf] = np.arange(len(unf))
        pos = np.full(inst.n_nodes, -1, dtype=np.int64)
        pos[cand] = np.arange(m)
        sel = post[t.inc_pl] > 0
        ent_pos = pos[t.inc_node[sel]]
        local = np.full(len(post), -1, dtype=np.int64)
        local[live] = np.arange(len(live))
        order = np.argsort(ent_pos, kind="stable")
        self.cand = cand
        self.pos = pos
        self.e = np.ascontiguousarray(inst.cost[np.ix_(cand, cand)])
        self.first = np.ascontiguousarray(inst.cost[belief.node, cand])
        self.inc_pl = np.ascontiguousarray(local[t.inc_pl[sel]][order])
        self.inc_ptr = np.searchsorted(ent_pos[order], np.arange(m + 1)).astype(np.int64)
        self.pl_obj = np.ascontiguousarray(col[t.obj[live]])
        self.pl_prob = np.ascontiguousarray(post[live])
        self.n_obj = len(unf)

    def positions(self, nodes: tuple[int, ...] | list[int]) -> np.ndarray:
        """Positions of ``nodes`` in the candidate list (every node must be a candidate)."""
        out = self.pos[np.asarray(nodes, dtype=np.int64)]
        if (out < 0).any() or len(out) != len(self.cand):
            raise PolicyError("a planned path must visit every candidate exactly once")
        return out

    def arrays(self) -> tuple:
        """``(e, first, inc_ptr, inc_pl, pl_obj, pl_prob, n_obj)`` for the kernels."""
        return (self.e, self.first, self.inc_ptr, self.inc_pl, self.pl_obj, self.pl_prob,
                self.n_obj)


def prepared(policy: Policy, belief: Belief) -> CostToGo:
    """The cost-to-go of a prepared ``rollout``/``mcts`` policy (its ``ctg_``), after checking
    that it was prepared, and for ``belief``'s instance.

    Raises
    ------
    PolicyError
        Not prepared, or prepared for another instance (both named).
    """
    ctg = getattr(policy, "ctg_", None)
    if ctg is None:
        raise PolicyError(f"policy {policy.name!r} is not prepared; call prepare first")
    if not same_instance(belief.instance, policy.instance_):
        raise PolicyError(f"policy {policy.name!r} was prepared for {policy.instance_.name!r}, "
                          f"not for {belief.instance.name!r}")
    return ctg
