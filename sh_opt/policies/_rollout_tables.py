"""``table-rollout``: rollout of table-completed base policies on a compiled belief core.

At a belief ``b`` every candidate node ``a`` gets the one-step value

.. math:: Q_1(b, a) = e_{n a} + \\sum_{(p, m) \\in \\mathrm{out}(b, a)} p \\,
          \\min_i J_{\\pi_i}(b \\oplus m),

the ``top`` best of them by :math:`Q_1` the two-step value :math:`Q_2` (one more minimum over
the successor's candidates in between), the ``top3`` best by :math:`Q_2` the three-step value
:math:`Q_3`, and the policy goes to the arg-min
(:func:`~sh_opt.policies.base.select`: relative ties 1e-9, then shorter travel, then node
order). Each base :math:`\\pi_i` plays a rule of
:data:`~sh_opt.policies._rollout_core.BASE_NAMES` while more objects are unfound than the exact
sub-hunt tables hold (:mod:`sh_opt.exact.tablebase`, built in :meth:`TableRollout.prepare`;
``k`` at most ``n_objects - 2``, so the tables never solve the whole hunt), and the tables'
optimal move once the unfound objects form one tabled sub-hunt. :math:`J_{\\pi_i}` is its
exact expected cost, computed by the compiled loop of
:func:`sh_opt.policies._rollout_kernels.base_value` and memoised on the canonical belief key
for as long as the policy stays prepared (a session keeps it, so later decisions of a hunt
reuse the first one's work).

Cost improvement: the policy is never worse than any of its bases in expectation, from every
belief (Bertsekas' rollout with several base heuristics; the argument is in
``formulations/anytime.md``, section 7, and ``tests/policies/test_table_rollout.py`` checks it
by exact evaluation against :class:`TableBase`). The decision is a function of the belief
key, so ``sh_opt.evaluate`` scores it exactly.
"""

from __future__ import annotations

import time
from typing import Any, ClassVar

import numpy as np

from ..belief import Belief
from ..errors import PolicyError
from ..instance import Instance
from .base import Policy, register, select
from .replan import same_instance

__all__ = ["TableRollout", "TableBase", "DEFAULT_TABLE_ENTRIES", "DEFAULT_BASES"]

#: Default bases: the paper's ratio rule, the nearest candidate and one step on the tables'
#: bound (the min over the three: measured, each alone leaves some hunt > 1% above the optimum;
#: ``formulations/results/table-rollout.md``).
DEFAULT_BASES = ("prob-prox", "proximity", "table-greedy")

#: Default budget of the sub-hunt tables: 2**26 float64 entries (512 MiB at most; 8 x 3
#: hunts get k = 5, 367 MiB, built in about 10 s; 7 x 3: k = 5, 120 MiB).
DEFAULT_TABLE_ENTRIES = 1 << 26

#: Default work limits of the lookahead (:class:`TableRollout`'s ``work_q1``, ``work_q3``,
#: ``work_cheap``; chosen on ``benchmarks/bench_rollout.py``,
#: ``formulations/results/table-rollout.md``). ``work_q3`` is off (0): with 40 the p95 per
#: decision at 24 support was 3.2 ms, but on 8 x 3 seeds 6-11 (not those it was chosen on)
#: four hunts ended 1.0-2.8% above the optimum; with 0 the worst of the 12 seeds is +1.02%
#: and the p95 10-11 ms (``formulations/results/table-rollout-seeds12.log``). ``work_cheap``
#: is 40 (was 60): on 77 hunts with proved optima (the 53 benchmark hunts, the 12-hunt holdout
#: and 12 fresh 7 x 3 / 8 x 3 hunts, seeds 18-23) the exact expected cost is the same as with
#: 60 to the last digit, and the p95 per decision at 21-24 support drops by about a third
#: (``formulations/results/table-rollout.md``, "Integration, fifth release").
WORK_Q1 = 60
WORK_Q3 = 0
WORK_CHEAP = 40
#: Defaults of the close calls at the decision itself (:class:`TableRollout`'s ``far3``,
#: ``extra3``, ``close3``; ``formulations/results/table-rollout.md``, "rollout4").
FAR3 = 0.05
EXTRA3 = 2
CLOSE3 = 0.025


def _check_int(name: str, value: Any, low: int) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise ValueError(f"{name}={value!r} not understood; expected an integer >= {low}")


class _TableCore(Policy):
    """Shared set-up: the compiled arrays, the tables and the memo of one instance."""

    expensive: ClassVar[bool] = True
    table_entries: int
    table_k: int | None
    hard: int

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        from . import _rollout_kernels as kern
        from ._rollout_core import build_arrays, new_scratch

        key = (self.table_entries, self.table_k)
        old = getattr(self, "tables_for_", None)
        if old is not None and same_instance(instance, old[0]) and old[1] == key:
            self.prepare_s_ = 0.0  # the tables are a function of the instance: kept
        else:
            t0 = time.perf_counter()
            self.data_, self.nodes_ = build_arrays(instance, self.table_entries, self.table_k)
            self.prepare_s_ = time.perf_counter() - t0
            self.tables_for_ = (instance, key)
        self.local_ = {int(g): i for i, g in enumerate(self.nodes_)}
        self.scratch_ = new_scratch(self.data_, self.hard)
        self.memo_ = kern.new_memo()
        self.decisions_: dict[tuple[int, int, int], int] = {}

    def _state(self, belief: Belief) -> tuple[int, int, int, np.ndarray]:
        """``(cur, visited, found, first)`` of a belief in the local numbering (checked)."""
        if getattr(self, "data_", None) is None:
            raise PolicyError(f"policy {self.name!r} is not prepared; call prepare first")
        if not same_instance(belief.instance, self.instance_):
            raise PolicyError(f"policy {self.name!r} was prepared for {self.instance_.name!r}, "
                              f"not for {belief.instance.name!r}")
        from ._rollout_core import local_state

        visited, cur = local_state(belief, self.local_)
        first = np.ascontiguousarray(self.instance_.cost[belief.node, self.nodes_])
        return max(cur, 0), visited, belief.found, first

    def warm_up(self, belief: Belief) -> None:
        """Compile (or load) the kernels on a finished state: no decision is made, so the
        first timed decision pays its own search."""
        from . import _rollout_kernels as kern

        d = self.data_
        cand = np.empty(d.n_nodes, dtype=np.int64)
        q = np.empty(d.n_nodes)
        first = np.zeros(d.n_nodes)
        bases = np.zeros(1, dtype=np.int64)
        kern.q_values(0, np.int64(0), np.int64(d.full), first, d, kern.new_memo(), bases,
                      np.zeros(3, dtype=np.int64), 1, 1, 1, 0.0, 1, 0.0, cand, q, self.scratch_)
        kern.base_move(0, 0, np.int64(0), np.int64(d.full), first, d, self.scratch_)

    def info(self) -> dict[str, Any]:
        d = getattr(self, "data_", None)
        if d is None:
            return {}
        return {"table_k": int(d.sub_k), "table_entries": int(len(d.sub_values)),
                "table_bytes": int(d.sub_values.nbytes), "prepare_s": self.prepare_s_,
                "memo_entries": len(self.memo_)}


@register
class TableRollout(_TableCore):
    """Rollout of table-completed base rules with exact cost-to-go, compiled (see the module).

    Parameters
    ----------
    bases
        Names of the base rules (distinct, among
        :data:`~sh_opt.policies._rollout_core.BASE_NAMES`).
    top
        The ``top`` best candidates by the one-step value also get the two-step value (0: one
        step only).
    top3
        The ``top3`` best candidates by the two-step value also get the three-step value (0:
        none), whose inner two-step values use ``top`` again.
    prune
        At the second step, score only this many candidates per state (plus the bases' moves
        and the nearest); 0: all.
    table_entries
        Budget of the sub-hunt tables (float64 entries; 0: no tables).
    table_k
        Largest tabled subset size (``None``: as large as the budget allows); at most
        ``n_objects - 2`` in any case.
    hard
        ``table-greedy`` bounds a successor where nothing is found by the ``hard`` tabled
        sub-hunts that are hardest at the state.
    work_q1, work_q3, work_cheap
        Work limits of the lookahead (0: never). A state's work estimate is its open nodes
        (unvisited, of the unfound objects' support) times the finds still to make before one
        table holds the unfound objects. Where it reaches ``work_q1`` the lookahead stops at
        one step, where it reaches ``work_q3`` at two; where it reaches ``work_cheap`` only
        the bases' own moves get every base's value, the other candidates the cheap rules'
        (``prob-prox``, ``proximity``, ``ratio-path`` among ``bases``). The estimate is a
        function of the state that never grows along a hunt, so the improvement property and
        determinism stay (``formulations/anytime.md``, section 7).
    far3
        At the decision itself, the ``top3`` candidates after the best get the three-step
        value only if their value is within ``far3`` (relative) of the best one's (0: always).
    extra3, close3
        Close calls at the decision itself: afterwards up to ``extra3`` more candidates get the
        three-step value, the least-valued first, while within ``close3`` (relative) of the
        least value. Chosen on 8 x 3 seed 11, whose first decision lost 1.02% by leaving the
        third-best candidate (2.4% above the best, 3% better once refined) unrefined; both
        rules read only values of the state, so determinism and the improvement property stay
        (``formulations/anytime.md``, section 7; measured in
        ``formulations/results/table-rollout.md``, "rollout4").
    """

    name = "table-rollout"
    #: Measured up to 24 support nodes (``formulations/results/table-rollout.md``); a batch
    #: that honours ``expensive`` skips it beyond (:func:`sh_opt.policies.rollout.too_slow`).
    max_support: ClassVar[int] = 24

    def __init__(self, bases: tuple[str, ...] | list[str] = DEFAULT_BASES, top: int = 4,
                 top3: int = 2, prune: int = 0, table_entries: int = DEFAULT_TABLE_ENTRIES,
                 table_k: int | None = None, hard: int = 4, work_q1: int = WORK_Q1,
                 work_q3: int = WORK_Q3, work_cheap: int = WORK_CHEAP,
                 far3: float = FAR3, extra3: int = EXTRA3, close3: float = CLOSE3) -> None:
        from ._rollout_core import BASE_NAMES

        bases = tuple(bases)
        if not bases or any(b not in BASE_NAMES for b in bases) or len(set(bases)) < len(bases):
            raise ValueError(f"bases={bases!r} not understood; expected distinct names among "
                             f"{', '.join(BASE_NAMES)}")
        _check_int("top", top, 0)
        _check_int("top3", top3, 0)
        _check_int("prune", prune, 0)
        _check_int("table_entries", table_entries, 0)
        if table_k is not None:
            _check_int("table_k", table_k, 2)
        _check_int("hard", hard, 1)
        _check_int("work_q1", work_q1, 0)
        _check_int("work_q3", work_q3, 0)
        _check_int("work_cheap", work_cheap, 0)
        _check_int("extra3", extra3, 0)
        for name, x in (("far3", far3), ("close3", close3)):
            if isinstance(x, bool) or not isinstance(x, int | float) or not 0 <= x < 1:
                raise ValueError(f"{name}={x!r} not understood; expected a number in [0, 1)")
        self.bases = bases
        self.top = top
        self.top3 = top3
        self.prune = prune
        self.table_entries = table_entries
        self.table_k = table_k
        self.hard = hard
        self.work_q1 = work_q1
        self.work_q3 = work_q3
        self.work_cheap = work_cheap
        self.extra3 = extra3
        self.close3 = float(close3)
        self.far3 = float(far3)

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        from ._rollout_core import BASE_NAMES

        self.base_ids_ = np.array([BASE_NAMES.index(b) for b in self.bases], dtype=np.int64)
        self.limits_ = np.array([self.work_q1, self.work_q3, self.work_cheap], dtype=np.int64)

    def q_values(self, belief: Belief) -> tuple[np.ndarray, np.ndarray]:
        """The candidates (global node indices, in order) and their lookahead values
        (``inf``: not scored, its lower bound is above the best)."""
        from . import _rollout_kernels as kern

        cur, visited, found, first = self._state(belief)
        d = self.data_
        cand = np.empty(d.n_nodes, dtype=np.int64)
        q = np.empty(d.n_nodes)
        nc = kern.q_values(cur, np.int64(visited), np.int64(found), first, d, self.memo_,
                           self.base_ids_, self.limits_, self.top, self.prune, self.top3,
                           self.far3, self.extra3, self.close3, cand, q, self.scratch_)
        glob = self.nodes_[cand[:nc]]
        order = np.argsort(glob)
        return glob[order], q[:nc][order]

    def choose(self, belief: Belief) -> int:
        hit = getattr(self, "decisions_", {}).get(belief.key)
        if hit is None or not same_instance(belief.instance, self.instance_):
            cand, q = self.q_values(belief)
            hit = self.decisions_[belief.key] = select(cand, q,
                                                       belief.instance.cost[belief.node, cand])
        return hit

    def info(self) -> dict[str, Any]:
        out = super().info()
        if out:
            steps = ("1-step" if self.top == self.top3 == 0
                     else f"3-step (top {self.top}, {self.top3})" if self.top3
                     else f"2-step (top {self.top})")
            out = {"method": f"{steps} rollout of table-completed {', '.join(self.bases)}",
                   "work_limits": {"q1": self.work_q1, "q3": self.work_q3,
                                   "cheap": self.work_cheap},
                   "close_calls": {"far3": self.far3, "extra3": self.extra3,
                                   "close3": self.close3}, **out}
        return out


class TableBase(_TableCore):
    """The base policy of ``table-rollout``: one rule, then the tables' optimal moves.

    Not registered (it is the reference the improvement property is checked against, and its
    exact cost from a belief is what :func:`~sh_opt.policies._rollout_kernels.base_value`
    computes).

    Parameters
    ----------
    rule
        A name of :data:`~sh_opt.policies._rollout_core.BASE_NAMES`.
    table_entries, table_k, hard
        As for :class:`TableRollout`.
    """

    name = "table-base"

    def __init__(self, rule: str = "prob-prox", table_entries: int = DEFAULT_TABLE_ENTRIES,
                 table_k: int | None = None, hard: int = 4) -> None:
        from ._rollout_core import BASE_NAMES

        if rule not in BASE_NAMES:
            raise ValueError(f"rule={rule!r} not understood; expected one of "
                             f"{', '.join(BASE_NAMES)}")
        _check_int("table_entries", table_entries, 0)
        if table_k is not None:
            _check_int("table_k", table_k, 2)
        _check_int("hard", hard, 1)
        self.rule = rule
        self.table_entries = table_entries
        self.table_k = table_k
        self.hard = hard

    def choose(self, belief: Belief) -> int:
        from . import _rollout_kernels as kern
        from ._rollout_core import BASE_NAMES

        cur, visited, found, first = self._state(belief)
        a = kern.base_move(BASE_NAMES.index(self.rule), cur, np.int64(visited),
                           np.int64(found), first, self.data_, self.scratch_)
        return int(self.nodes_[a])

    def value(self, belief: Belief) -> float:
        """Exact expected cost of finishing from ``belief`` (direct moves), compiled."""
        from . import _rollout_kernels as kern
        from ._rollout_core import BASE_NAMES

        cur, visited, found, _ = self._state(belief)
        if belief.node not in self.local_:
            raise PolicyError("value: the robot must stand on a support node or the start")
        return float(kern.base_value(BASE_NAMES.index(self.rule), cur, np.int64(visited),
                                     np.int64(found), self.data_, self.memo_, self.scratch_))
