"""The closed-loop Bayes-optimal policy: ``sh_opt.solve``.

The optimal expected remaining cost of a state (robot at ``c``, visited set ``V``, found set
``F``) satisfies

.. math::

    V^*(c, V, F) = \\min_{m \\in C(V, F)} \\Big[ e_{c m}
        + \\sum_{S} P(S \\mid m) \\, V^*(m, V \\cup \\{m\\}, F \\cup S) \\Big],
    \\qquad V^*(\\cdot, \\cdot, \\text{all}) = 0,

where ``C`` are the nodes with positive posterior probability of showing an unfound object and
``S`` runs over the sets of objects that may be seen at ``m``. :func:`solve` computes it by a
memoised, budgeted depth-first branch-and-bound (:mod:`sh_opt.exact._kernel`, compiled with
numba) with the admissible bounds of :mod:`sh_opt.exact.bounds` and the exact sub-hunt tables
of :mod:`sh_opt.exact.tablebase`, and returns the policy with certified bounds. The optimum is
the same under the ``direct`` and ``walk`` movement models (see ``formulations/optimal.md``,
"Walk movement").

The search outcome is public: :class:`PolicyTable` (canonical state -> move, re-solving off the
table) is what :class:`sh_opt.policies.optimal.OptimalPolicy` plays, saves and loads.
"""

from __future__ import annotations

import hashlib
import io
import json
import math
import os
import time
import warnings
from dataclasses import dataclass, field
from typing import TYPE_CHECKING, Any

import numpy as np

from ..errors import PolicyError
from ..hunt import check_movement
from ..instance import Instance
from ..status import SolveStatus
from ._deadline import Deadline
from ._problem import Problem, SearchConfig, _kernel, _Table

if TYPE_CHECKING:
    from ..belief import Belief
    from ..policies.optimal import OptimalPolicy


__all__ = ["solve", "SolveResult", "SolveStatus", "PolicyTable", "SearchConfig",
           "instance_checksum", "POLICY_FILE_FORMAT"]

#: Relative tolerance of the consistency checks between bounds and values.
_RTOL = 1e-9
_FIRST_CHUNK = 1 << 14
#: Under a time limit the first run is short, so that the expansion rate that sizes the next
#: runs is measured early (a long first run overshot a 60 s limit by 20 s at load 10).
_FIRST_CHUNK_TIMED = 1 << 11
#: With a limit, each run asks "is the optimum below lower + _BISECT * (upper - lower)?"
_BISECT = 0.25
#: The returned policy is improved (:func:`_improved_value`) at its states with at most this
#: many relevant visited nodes (0: the first decision after the look at the start), among
#: the ``_IMPROVE_WIDTH`` moves of least Q bound. Measured on 8 x 3 seed 0 after a 5 s search:
#: level 1, width 2 took 0.66 s and gave 8,736.7 against 8,814.2 without (level 0: no gain;
#: width 4: the same value in 4.2 s).
_IMPROVE_LEVEL = 1
_IMPROVE_WIDTH = 2
#: Under a time limit, the search stops at least this share of it before the end, for the
#: final evaluations (the hybrid policy, its improvement, the incumbent's rule).
_RESERVE_SHARE = 0.1
#: Default limit on the solver's memory: memo table, subset tables (at most half) and data.
MAX_MEMORY_BYTES = 4 << 30
#: Format tag of a saved policy file (``PolicyTable.save``).
POLICY_FILE_FORMAT = "sh_opt-policy/1"


def instance_checksum(instance: Instance) -> str:
    """SHA-256 of the instance's content (its canonical JSON text, name and metadata left
    out): a saved policy records it and refuses any instance with another checksum."""
    data = instance.to_dict()
    data.pop("name", None)
    data.pop("metadata", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()


class PolicyTable:
    """The outcome of a search: the move of every canonical state the policy reaches.

    A belief whose state is not in the table (the robot deviated, or the ``walk`` movement
    passed other nodes) is solved again from that belief (with the table's limits), and the
    answer is kept; the moves already in the table are never replaced, so a limited policy
    keeps the exact value that was reported for it.

    Parameters
    ----------
    instance : Instance
        The instance.
    problem : Problem
        The instance in the solver's numbering.
    actions : dict
        Canonical state key -> move (solver index).
    time_limit, max_states : float, int or None
        Limits of each re-solve.
    """

    def __init__(self, instance: Instance, problem: Problem, actions: dict[int, int], *,
                 time_limit: float | None = None, max_states: int | None = None) -> None:
        self.instance = instance
        self.problem = problem
        self.actions = actions
        self.time_limit = time_limit
        self.max_states = max_states
        self._extra: dict[int, tuple[Problem, dict[int, int]]] = {}

    def __len__(self) -> int:
        return len(self.actions)

    def __repr__(self) -> str:
        return f"PolicyTable({self.instance.name!r}, {len(self.actions)} states)"

    def move(self, belief: Belief) -> int:
        """The policy's next node (instance index) from ``belief`` (re-solving off the table).

        Raises
        ------
        PolicyError
            If the belief is of another instance or every object is found.
        """
        if belief.instance is not self.instance:
            raise PolicyError("policy 'optimal': the belief is of another instance than the "
                              f"one solved ({self.instance.name!r})")
        if belief.done:
            raise PolicyError("policy 'optimal' asked for a move after every object was found")
        problem, actions = self._for_node(belief.node)
        cur, visited, found = problem.state(belief.node, belief.visited, belief.found)
        key = problem.key(cur, visited, found)
        if key not in actions:
            out = _search(problem, (cur, visited, found, False), self.time_limit,
                          self.max_states, time.perf_counter())
            actions.update({k: m for k, m in out["actions"].items() if k not in actions})
        return int(problem.nodes[actions[key]])

    def rebind(self, instance: Instance) -> PolicyTable:
        """The same table for another object with the same content (checksum checked).

        Raises
        ------
        PolicyError
            If ``instance`` has other content.
        """
        if instance_checksum(instance) != instance_checksum(self.instance):
            raise PolicyError(f"the policy table of {self.instance.name!r} cannot play "
                              f"{instance.name!r}, an instance with other content")
        return PolicyTable(instance, Problem(instance, config=self.problem.config),
                           self.actions, time_limit=self.time_limit, max_states=self.max_states)

    def _for_node(self, node: int) -> tuple[Problem, dict[int, int]]:
        if node in self.problem.local:
            return self.problem, self.actions
        if node not in self._extra:
            self._extra[node] = (Problem(self.instance, extra=node, config=self.problem.config),
                                 {})
        return self._extra[node]

    # ------------------------------------------------------------------ files
    def save(self, path: str | os.PathLike[str], meta: dict[str, Any] | None = None) -> None:
        """Write the table (and the instance, with its checksum) to ``path`` (``.npz``).

        Written whole or not at all. ``meta`` (JSON types) is stored alongside, e.g. the
        solve's expected cost and status.
        """
        from .._io import atomic_write
        from ..formats.json_format import dumps

        keys = np.fromiter(self.actions.keys(), dtype=np.int64, count=len(self.actions))
        acts = np.fromiter(self.actions.values(), dtype=np.int64, count=len(self.actions))
        header = {"format": POLICY_FILE_FORMAT, "checksum": instance_checksum(self.instance),
                  "time_limit": self.time_limit, "max_states": self.max_states,
                  "meta": meta or {}}
        buf = io.BytesIO()
        np.savez_compressed(buf, keys=keys, actions=acts,
                            header=np.array(json.dumps(header)),
                            instance=np.array(dumps(self.instance)))
        atomic_write(path, buf.getvalue())

    @classmethod
    def load(cls, path: str | os.PathLike[str],
             instance: Instance | None = None) -> tuple[PolicyTable, dict[str, Any]]:
        """Read a table written by :meth:`save`; returns ``(table, meta)``.

        With ``instance``, the table is for that instance object, which must have the saved
        content (checksum); without, for the instance stored in the file.

        Raises
        ------
        PolicyError
            If the file is not a policy file, or ``instance`` has another checksum.
        """
        from ..formats.json_format import loads

        try:
            with np.load(path, allow_pickle=False) as data:
                header = json.loads(str(data["header"]))
                keys, acts = data["keys"], data["actions"]
                stored = str(data["instance"])
        except (OSError, ValueError, KeyError) as exc:
            if isinstance(exc, FileNotFoundError):
                raise
            raise PolicyError(f"{os.fspath(path)}: not an sh_opt policy file ({exc})") from None
        if header.get("format") != POLICY_FILE_FORMAT:
            raise PolicyError(f"{os.fspath(path)}: format {header.get('format')!r} is not "
                              f"{POLICY_FILE_FORMAT!r}")
        if instance is None:
            instance = loads(stored)
        if instance_checksum(instance) != header["checksum"]:
            raise PolicyError(
                f"{os.fspath(path)}: the policy was solved for another instance (checksum "
                f"{header['checksum'][:12]}...), not {instance.name!r} "
                f"({instance_checksum(instance)[:12]}...)"
            )
        table = cls(instance, Problem(instance), dict(zip(keys.tolist(), acts.tolist(),
                                                          strict=True)),
                    time_limit=header.get("time_limit"), max_states=header.get("max_states"))
        return table, header.get("meta", {})


@dataclass(frozen=True, repr=False)
class SolveResult:
    """The Bayes-optimal policy of an instance, or the best policy found within the limits.

    Attributes
    ----------
    policy : OptimalPolicy
        The returned policy (registry name ``"optimal"``), ready to drive hunts or sessions.
    expected_cost : float
        Exact expected travel cost of ``policy`` (the upper bound).
    lower_bound : float
        Certified lower bound on the optimal expected cost (equal to ``expected_cost`` if
        optimal).
    status : SolveStatus
        ``OPTIMAL``, or the limit that stopped the search.
    states_expanded : int
        Search-state expansions (re-expansions after a budget stop included).
    states_stored : int
        Entries of the memo table at the end.
    peak_memory_bytes : int
        Largest total size of the solver's arrays (memo, subset and policy tables, data).
    runtime_s : float
        Wall time.
    incumbent : float
        Exact value of the initial upper bound: the better of the ratio policy and the
        one-step look-ahead on the bounds (if its evaluation fitted the time limit).
    table : PolicyTable
        The search outcome the policy plays.
    instance : str
        Name of the instance.
    table_k : int
        Size of the exact sub-hunt tables used (0: none).
    """

    policy: OptimalPolicy
    expected_cost: float
    lower_bound: float
    status: SolveStatus
    states_expanded: int
    states_stored: int
    peak_memory_bytes: int
    runtime_s: float
    incumbent: float
    table: PolicyTable | None = field(default=None, compare=False)
    instance: str = ""
    table_k: int = 0

    def __post_init__(self) -> None:
        if self.runtime_s < 0:
            raise ValueError(f"runtime_s = {self.runtime_s} < 0 not understood.")
        if not (math.isfinite(self.expected_cost) and math.isfinite(self.lower_bound)):
            raise ValueError(
                f"expected_cost {self.expected_cost} and lower bound {self.lower_bound} must "
                "be finite"
            )
        if self.lower_bound > self.expected_cost * (1 + _RTOL) + 1e-12:
            raise ValueError(
                f"lower bound {self.lower_bound} exceeds the expected cost {self.expected_cost}"
            )
        if self.status is SolveStatus.OPTIMAL and self.gap > 1e-7:
            raise ValueError(f"status optimal with a gap of {self.gap}")
        if self.states_expanded < 0 or self.states_stored < 0 or self.peak_memory_bytes < 0:
            raise ValueError("counts must be non-negative")

    @property
    def value(self) -> float:
        """Deprecated spelling of :attr:`expected_cost` (kept for one release)."""
        warnings.warn("SolveResult.value is deprecated; use SolveResult.expected_cost",
                      DeprecationWarning, stacklevel=2)
        return self.expected_cost

    @property
    def gap(self) -> float:
        """Relative optimality gap ``(expected_cost - lower_bound) / expected_cost``."""
        c = self.expected_cost
        return 0.0 if c <= 0 else max(0.0, (c - self.lower_bound) / c)

    def to_dict(self) -> dict[str, Any]:
        """Plain JSON types, the names of ``formulations/vocabulary.md``."""
        return {
            "instance": self.instance,
            "policy": "optimal",
            "method": "exact",
            "status": self.status.value,
            "expected_cost": self.expected_cost,
            "lower_bound": self.lower_bound,
            "gap": self.gap,
            "incumbent": self.incumbent,
            "states_expanded": self.states_expanded,
            "states_stored": self.states_stored,
            "peak_memory_bytes": self.peak_memory_bytes,
            "table_k": self.table_k,
            "runtime_s": self.runtime_s,
        }

    def __repr__(self) -> str:
        return (f"SolveResult({self.instance!r}, status={self.status.value!r}, "
                f"expected_cost={self.expected_cost:.6g}, lower_bound={self.lower_bound:.6g}, "
                f"gap={100 * self.gap:.3g}%, runtime_s={self.runtime_s:.3g})")

    def summary(self) -> str:
        """One line: status, expected cost, bound, gap, states, run time."""
        return (
            f"{self.status.value}: expected cost {self.expected_cost:.6g}, lower bound "
            f"{self.lower_bound:.6g}, gap {100 * self.gap:.3g}%, {self.states_expanded} states "
            f"expanded, {self.runtime_s:.3g} s"
        )

    def save_policy(self, path: str | os.PathLike[str]) -> None:
        """Save the policy (:meth:`PolicyTable.save`, with this result's numbers)."""
        if self.table is None:
            raise PolicyError("this result holds no policy table to save")
        self.table.save(path, meta=self.to_dict())


def _policy_value(
    prob: Problem, memo: _Table, root: tuple[int, int, int, bool], bounds: _Table | None = None,
    deadline: Deadline | None = None, moves: _Table | None = None,
) -> tuple[float, _Table] | None:
    """Exact value and table of the hybrid policy: the moves of ``moves`` (default: none),
    else the memo's optimal moves, else the look-ahead on the child bounds of ``bounds``
    (default: the memo's). ``None`` if ``deadline`` stopped the evaluation first."""
    K = _kernel()
    bounds = memo if bounds is None else bounds
    moves = _Table(1) if moves is None else moves
    ev = _Table()
    frozen = np.zeros(K.N_COUNTERS, dtype=np.int64)  # no room: the memo gets no new entries
    while True:
        if deadline is not None:
            deadline.arm(ev.ctr)
        cur, visited, found, observe = root
        value = K.policy_value(cur, visited, found, 0 if observe else 1, observe, prob.pb,
                               memo.arrays, moves.arrays, bounds.arrays, ev.arrays, prob.sc,
                               ev.ctr, frozen)
        if ev.ctr[K.C_STOP]:
            return None
        if not ev.ctr[K.C_FULL]:
            return float(value), ev
        ev.grow()


def _improved_value(
    prob: Problem, memo: _Table, root: tuple[int, int, int, bool], level: int,
    deadline: Deadline | None = None, width: int = 1 << 30, bounds: _Table | None = None,
) -> tuple[float, _Table] | None:
    """Exact value and table of the hybrid policy improved at its top states (those with at
    most ``level`` relevant visited nodes, valuing the ``width`` moves of least Q bound:
    :func:`sh_opt.exact._kernel.improved_value`):
    the improved moves are chosen first, then the policy they make is evaluated exactly.
    ``None`` if ``deadline`` stopped either step."""
    K = _kernel()
    bounds = memo if bounds is None else bounds
    ev, iv = _Table(), _Table()
    frozen = np.zeros(K.N_COUNTERS, dtype=np.int64)
    cur, visited, found, observe = root
    while True:
        if deadline is not None:
            deadline.arm(ev.ctr)
        K.improved_value(cur, visited, found, 0 if observe else 1, observe, level, width, prob.pb,
                         memo.arrays, bounds.arrays, ev.arrays, iv.arrays, prob.sc, ev.ctr,
                         iv.ctr, frozen)
        if ev.ctr[K.C_STOP]:
            return None
        if ev.ctr[K.C_FULL]:
            ev.grow()
        elif iv.ctr[K.C_FULL]:
            iv.grow()
        else:
            break
    del ev
    return _policy_value(prob, memo, root, bounds, deadline=deadline, moves=iv)


def _ratio_value(prob: Problem, root: tuple[int, int, int, bool]) -> tuple[float, _Table]:
    """Exact value and table of the ratio policy (:func:`sh_opt.exact._kernel.greedy_value`):
    cheap, evaluated under any time limit so that a solve always has a policy to return."""
    K = _kernel()
    ev = _Table()
    while True:
        cur, visited, found, observe = root
        value = K.greedy_value(cur, visited, found, 0 if observe else 1, observe, prob.pb,
                               ev.arrays, prob.sc, ev.ctr)
        if not ev.ctr[K.C_FULL]:
            return float(value), ev
        ev.grow()


def solve(
    instance: Instance,
    time_limit: float | None = None,
    *,
    max_states: int | None = None,
    max_memory_bytes: int | None = MAX_MEMORY_BYTES,
    movement: str = "direct",
    config: SearchConfig | None = None,
) -> SolveResult:
    """The Bayes-optimal policy of an instance, with certified bounds.

    Parameters
    ----------
    instance : Instance
        The instance.
    time_limit : float or None
        Wall-time limit in seconds (``None``: none), the subset tables' construction
        included. On reaching it, the best policy found is returned with status
        ``TIME_LIMIT``.
    max_states : int or None
        Limit on the state expansions (machine-independent; status ``STATE_LIMIT``).
    max_memory_bytes : int or None
        The subset tables get at most half of it, the memo table is not grown beyond it
        (status ``MEMORY_LIMIT``).
    movement : str
        ``"direct"`` or ``"walk"``: the optimum is the same under both.
    config : SearchConfig or None
        Search settings (subset tables, child bounds); the defaults are the measured best.

    Returns
    -------
    SolveResult
        ``expected_cost`` is the exact expected cost of ``policy``; ``lower_bound`` is
        certified.

    Raises
    ------
    ValueError
        For a negative or NaN limit or an unknown movement.

    Examples
    --------
    >>> import sh_opt
    >>> inst = sh_opt.Instance.from_matrix(
    ...     [[0, 1, 2], [1, 0, 1], [2, 1, 0]], {"mug": {"1": 0.5, "2": 0.5}})
    >>> res = sh_opt.solve(inst)
    >>> res.status.value, res.expected_cost
    ('optimal', 1.5)
    """
    # the walk optimum equals the direct one (a direct robot can target every node it passes
    # at no extra cost; free observations never hurt), and the re-planning policy attains it
    # under walk: checked against the exact walk recursion in tests/exact/test_walk_optimum.py
    check_movement(movement)
    _check_limits(time_limit, max_states, max_memory_bytes)
    t0 = time.perf_counter()
    prob = Problem(instance, config=_with_memory(config, max_memory_bytes))
    result = _search(prob, (prob.local[instance.start], 0, 0, True), time_limit, max_states, t0,
                     max_memory_bytes)
    from ..policies.optimal import OptimalPolicy

    table = PolicyTable(instance, prob, result.pop("actions"), time_limit=time_limit,
                        max_states=max_states)
    policy = OptimalPolicy.from_table(table, time_limit=time_limit, max_states=max_states)
    res = SolveResult(policy=policy, runtime_s=time.perf_counter() - t0, table=table,
                      instance=instance.name, table_k=prob.tables.k, **result)
    policy.result_ = res
    return res


def _check_limits(time_limit, max_states, max_memory_bytes) -> None:
    for name, lim in (("time_limit", time_limit), ("max_states", max_states),
                      ("max_memory_bytes", max_memory_bytes)):
        if lim is not None and not lim >= 0:  # (NaN too)
            raise ValueError(f"{name} = {lim} not understood; expected a number >= 0.")


def _with_memory(config: SearchConfig | None, max_memory_bytes: int | None) -> SearchConfig:
    """The config, its table budget capped at half the memory limit."""
    from dataclasses import replace

    from .tablebase import DEFAULT_MAX_ENTRIES

    config = SearchConfig() if config is None else config
    budget = DEFAULT_MAX_ENTRIES if config.max_table_entries is None else config.max_table_entries
    if max_memory_bytes is not None:
        budget = min(budget, max_memory_bytes // 16)
    return replace(config, max_table_entries=int(budget))


def _search(
    prob: Problem, root: tuple, time_limit, max_states, t0: float,
    max_memory_bytes: int | None = MAX_MEMORY_BYTES,
) -> dict:
    """The search loop: budgeted runs from the root until settled or out of budget.

    Under a time limit every phase is bounded by the wall clock: the subset tables by their
    share (:meth:`Problem.ensure_tables`), the kernel calls by a :class:`Deadline` (the search
    stops at the limit minus a reserve for the final evaluation, the evaluations at the
    limit; a stopped evaluation is discarded). The ratio policy alone is evaluated whatever
    the limit (microseconds per state), so that there is always a policy with an exact value
    to return.
    """
    K = _kernel()
    end = None if time_limit is None else t0 + time_limit
    prob.ensure_tables(None if end is None else 0.5 * (end - time.perf_counter()))
    memo = _Table()
    ratio = _ratio_value(prob, root)
    with Deadline(end) as hard:
        t_eval = time.perf_counter()
        look = _policy_value(prob, memo, root, deadline=hard)
        # keep time for the final evaluation of the returned policy (its bounds come from the
        # memo, the moves of settled states are read without bounds: cheaper than this one)
        reserve = max(3 * (time.perf_counter() - t_eval),
                      0.0 if time_limit is None else _RESERVE_SHARE * time_limit)
        found_ = [ratio] + ([look] if look is not None else [])
        incumbent, greedy = min(found_, key=lambda c: c[0])
        peak = prob.nbytes + memo.nbytes + sum(t.nbytes for _, t in found_)
        with Deadline(None if end is None else end - reserve) as soft:
            soft.arm(memo.ctr)
            lower, status, peak = _run(prob, root, memo, incumbent, soft, max_states,
                                       max_memory_bytes, peak,
                                       bisect=time_limit is not None or max_states is not None)
        candidates = [(incumbent, greedy)]
        # the memo's optimal moves, else a look-ahead: on the static bounds (those of the
        # memo favour the moves the search left unexplored: measured worse at 30 support),
        # on the memo's, and on the static ones improved at the first decisions; each kept
        # only if its exact evaluation fits the time limit
        evals = [lambda: _policy_value(prob, memo, root, deadline=hard)]
        if status is not SolveStatus.OPTIMAL:
            evals = [lambda: _policy_value(prob, memo, root, bounds=_Table(), deadline=hard),
                     evals[0],
                     lambda: _improved_value(prob, memo, root, _IMPROVE_LEVEL, hard,
                                             width=_IMPROVE_WIDTH, bounds=_Table())]
        for evaluation in evals:
            got = evaluation()
            if got is not None:
                candidates.append(got)
    if status is SolveStatus.OPTIMAL and len(candidates) == 1 and (
            abs(incumbent - lower) > 1e-7 * max(1.0, incumbent)):
        # the optimum is proved but its policy's evaluation did not fit the time limit
        status = SolveStatus.TIME_LIMIT
    peak = max(peak, prob.nbytes + memo.nbytes + sum(t.nbytes for _, t in candidates))
    value, table = min(candidates, key=lambda c: c[0])
    if lower > value * (1 + _RTOL) + 1e-12 or (
        status is SolveStatus.OPTIMAL and abs(value - lower) > 1e-7 * max(1.0, value)
    ):
        raise RuntimeError(f"solver inconsistency: policy value {value}, lower bound {lower}")
    if status is SolveStatus.OPTIMAL:
        lower = value
    return dict(
        expected_cost=value,
        lower_bound=min(lower, value),
        status=status,
        states_expanded=int(memo.ctr[K.C_EXPANDED]),
        states_stored=int(memo.ctr[K.C_ENTRIES]),
        peak_memory_bytes=int(peak),
        incumbent=incumbent,
        actions=table.actions(),
    )


def _run(prob: Problem, root: tuple, memo: _Table, incumbent: float, deadline: Deadline,
         max_states: int | None, max_memory_bytes: int | None, peak: int,
         bisect: bool) -> tuple[float, SolveStatus, int]:
    """Budgeted kernel runs from the root until the optimum is settled or a limit is reached;
    returns ``(lower_bound, status, peak_bytes)``."""
    K = _kernel()
    beta = incumbent * (1 + 1e-9) + 1e-12  # the optimum lies below: the search settles it
    target = beta
    chunk = _FIRST_CHUNK if deadline.at is None else _FIRST_CHUNK_TIMED
    lower, status, rate = 0.0, None, None
    cur, visited, found, observe = root
    memo_limit = None if max_memory_bytes is None else max_memory_bytes - prob.nbytes
    while status is None:
        ctr = memo.ctr
        allowed = chunk
        if max_states is not None:
            allowed = min(allowed, max_states - int(ctr[K.C_EXPANDED]))
        if deadline.at is not None:
            left = deadline.left()
            if left <= 0:
                allowed = 0
            elif rate:  # (rate * left is infinite under an infinite time limit)
                allowed = min(allowed, int(min(rate * left, allowed)) + 1)
        ctr[K.C_MAX_EXPAND] = ctr[K.C_EXPANDED] + max(allowed, 0)
        ctr[K.C_ABORT] = 0
        t1, e1 = time.perf_counter(), int(ctr[K.C_EXPANDED])
        value, exact = K.search(cur, visited, found, target, 0 if observe else 1, observe,
                                prob.pb, memo.arrays, prob.sc, ctr)
        peak = max(peak, prob.nbytes + memo.nbytes)
        if ctr[K.C_FULL]:
            if memo_limit is None or 3 * memo.nbytes <= memo_limit:
                memo.grow()  # (old and new table coexist while growing)
                continue
            lower = max(lower, value)  # stopped by the full table: still a lower bound
            status = SolveStatus.MEMORY_LIMIT
            break
        rate = (int(ctr[K.C_EXPANDED]) - e1) / max(time.perf_counter() - t1, 1e-6)
        if exact:  # the optimum (it is below the target)
            lower, status = value, SolveStatus.OPTIMAL
            break
        lower = max(lower, value)  # a fail-high (>= target) or, if stopped, a weaker bound
        if lower >= incumbent * (1 - 1e-9):  # the incumbent is proven optimal
            status = SolveStatus.OPTIMAL
        elif ctr[K.C_ABORT]:
            chunk *= 2
            if max_states is not None and ctr[K.C_EXPANDED] >= max_states:
                status = SolveStatus.STATE_LIMIT
            elif deadline.passed:
                status = SolveStatus.TIME_LIMIT
        if bisect:  # anytime bounds: settle "optimum < target?" half-way up the gap
            target = lower + _BISECT * (beta - lower)
    return lower, status, peak
