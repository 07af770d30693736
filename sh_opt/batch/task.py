"""One batch task: every requested policy on one instance, as rows of the result schema.

A task is self-contained and picklable (it names its file, or carries its instance), so any
executor can run it anywhere. Its random stream is derived from the run's base seed and the
task's identity (the ``instance`` key), never from the order in which tasks run; and every
policy of the task meets the same simulated hunts (common random numbers), so the gaps
between policies are paired.

Per instance, the task computes once:

* the expected offline optimum (the perfect-information bound, clairvoyant
  ``offline-optimal``), exactly where the enumeration fits, else by Monte-Carlo;
* if the run asks for the ``optimal`` policy, the exact solve (:func:`sh_opt.solve`) with its
  optimum or, at the time limit, its certified lower bound;

and then, per policy, its expected cost (:func:`sh_opt.exact.evaluate`, ``method`` exact,
monte-carlo or auto), its mean decision time and its wall time.
"""

from __future__ import annotations

import hashlib
import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..errors import ShOptError
from ..instance import Instance
from ..policies.base import Policy, get

__all__ = ["Settings", "Task", "TaskResult", "run_task", "task_seed", "OFFLINE", "OPTIMAL",
           "MAX_STATES"]

OFFLINE = "offline-optimal"
OPTIMAL = "optimal"
METHODS = ("exact", "monte-carlo", "auto")

MAX_STATES = 100_000
"""Default belief-state limit of one exact evaluation in a batch. The paper-rule and 6-8 x 3
instances need at most ~15,000 states; an instance far beyond (TPP-converted hunts of 50 nodes)
costs about 10 s per policy to find out, then ``auto`` simulates instead."""


@dataclass(frozen=True)
class Settings:
    """Settings shared by every task of a run (they decide the numbers; see the store).

    Attributes
    ----------
    method
        ``"exact"``, ``"monte-carlo"`` or ``"auto"`` (exact where it fits, else Monte-Carlo).
    hunts
        Simulated hunts per instance for Monte-Carlo (at least 2, for a confidence interval).
    seed
        Base seed of the run (non-negative).
    movement
        ``"direct"`` or ``"walk"``.
    time_limit
        Time limit of the exact solver per instance, in seconds (``None``: no limit).
    max_states
        Limit on the belief states of one exact evaluation.
    """

    method: str = "auto"
    hunts: int = 1000
    seed: int = 0
    movement: str = "direct"
    time_limit: float | None = 60.0
    max_states: int = MAX_STATES

    def __post_init__(self) -> None:
        from ..hunt import check_movement

        if self.method not in METHODS:
            known = ", ".join(METHODS)
            raise ValueError(f"unknown method {self.method!r}; expected one of {known}")
        for name, low in (("hunts", 2), ("seed", 0), ("max_states", 1)):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < low:
                raise ValueError(f"{name} must be an integer >= {low}, got {v!r}")
        check_movement(self.movement)
        if self.time_limit is not None and not (self.time_limit > 0):
            raise ValueError(f"time_limit must be positive (seconds), got {self.time_limit!r}")

    def to_dict(self) -> dict[str, Any]:
        """Plain settings (what the result store compares on resume)."""
        return asdict(self)


@dataclass(frozen=True)
class Task:
    """Policies to run on one instance."""

    instance_id: str
    source: str | Instance
    policies: tuple[str | Policy, ...]
    solve: bool
    settings: Settings


@dataclass
class TaskResult:
    """What a task produced: its rows, its failures (rows with status ``"failed"``), or an
    input error (the instance could not be read: no rows)."""

    instance_id: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    input_error: str | None = None


def task_seed(base_seed: int, instance_id: str) -> int:
    """The 64-bit seed of a task: a function of the run's base seed and the task identity only.

    >>> task_seed(0, "a.json") == task_seed(0, "a.json") != task_seed(1, "a.json")
    True
    """
    digest = int.from_bytes(hashlib.sha256(instance_id.encode("utf-8")).digest()[:8], "little")
    state = np.random.SeedSequence([int(base_seed), digest]).generate_state(2, np.uint32)
    return int(state[0]) | (int(state[1]) << 32)


class _Timed(Policy):
    """A policy wrapper that times every call of ``choose`` (and changes nothing else)."""

    def __init__(self, inner: Policy) -> None:
        self.inner_ = inner
        self.name = inner.name  # type: ignore[misc]
        self.clairvoyant = inner.clairvoyant  # type: ignore[misc]
        self.deterministic = inner.deterministic  # type: ignore[misc]
        self.calls_ = 0
        self.spent_ = 0.0

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        # a policy already prepared for this instance (the solver's `optimal`) is not redone
        if getattr(self.inner_, "instance_", None) is not instance:
            self.inner_.prepare(instance, rng)

    def reveal(self, arrangement: tuple[int, ...]) -> None:
        self.inner_.reveal(arrangement)

    def choose(self, belief: Any) -> int:
        t0 = time.perf_counter()
        target = self.inner_.choose(belief)
        self.spent_ += time.perf_counter() - t0
        self.calls_ += 1
        return target

    def info(self) -> dict[str, Any]:
        return self.inner_.info()

    @property
    def mean_decision_s(self) -> float:
        return self.spent_ / self.calls_ if self.calls_ else 0.0


def _ratio(a: float, b: float) -> float:
    if math.isnan(a) or math.isnan(b):
        return math.nan
    if b == 0:
        return 1.0 if a == 0 else math.inf
    return a / b


_WARM = False


def _warm_up(solve: Any) -> None:
    """Solve a 3-node instance once per process, untimed: the solver's compiled kernels are
    built on first use, and that one-off cost must not be counted as the first task's time."""
    global _WARM
    if not _WARM:
        solve(Instance.from_matrix([[0, 1, 2], [1, 0, 1], [2, 1, 0]],
                                   {"a": {"1": 0.5, "2": 0.5}, "b": {"2": 1.0}}))
        _WARM = True


def _gap(cost: float, reference: float) -> float:
    """``cost / reference - 1``; within a relative 1e-9 (rounding noise) it is exactly 0."""
    g = _ratio(cost, reference) - 1
    return 0.0 if abs(g) <= 1e-9 else g


def _message(exc: BaseException) -> str:
    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    return text if isinstance(exc, ShOptError) else f"{type(exc).__name__}: {text}"


class _Run:
    """The state of one task while it runs."""

    def __init__(self, task: Task, instance: Instance) -> None:
        from ..exact import evaluate

        self.task = task
        self.inst = instance
        self.s = task.settings
        self.evaluate = evaluate
        self.seed = task_seed(self.s.seed, task.instance_id)
        self.solved: Any = None  # the solver's result, if the run solves
        self.solve_time = math.nan
        self.errors: list[str] = []

    def evaluate_policy(self, policy: Policy) -> tuple[Any, float, float]:
        """(evaluation, mean decision time, wall time) of one policy."""
        timed = _Timed(policy)
        t0 = time.perf_counter()
        ev = self.evaluate(
            self.inst, timed, self.s.movement, method=self.s.method,
            max_states=self.s.max_states, n_hunts=self.s.hunts, seed=self.seed,
        )
        return ev, timed.mean_decision_s, time.perf_counter() - t0

    def solve(self) -> None:
        from ..exact.solve import solve

        _warm_up(solve)
        t0 = time.perf_counter()
        try:
            self.solved = solve(self.inst, time_limit=self.s.time_limit,
                                movement=self.s.movement)
        except Exception as exc:  # the bound is optional; the optimal row reports the failure
            self.errors.append(f"{self.task.instance_id}: exact solve: {_message(exc)}")
        self.solve_time = time.perf_counter() - t0

    def status(self) -> tuple[str, float, float]:
        """(status, optimum, solver lower bound) of the instance."""
        if not self.task.solve or self.solved is None:
            return "not_solved", math.nan, math.nan
        res = self.solved
        status = str(getattr(res.status, "value", res.status)).lower().replace("-", "_")
        lb = float(res.lower_bound)
        if status == "optimal":
            return "optimal", float(res.value), lb
        return status, math.nan, lb  # time_limit, state_limit or memory_limit

    def rows(self) -> TaskResult:
        inst, task = self.inst, self.task
        if task.solve:
            self.solve()
        status, optimum, solver_lb = self.status()
        offline = offline_bound = math.nan
        offline_ev = None
        try:
            off_policy = get(OFFLINE)
            offline_ev = self.evaluate_policy(off_policy)
            offline = offline_bound = float(offline_ev[0].expected_cost)
            if off_policy.info().get("optimal") is False:
                # a covering solve stopped at its limit: that path's cost is no lower bound
                offline_bound = math.nan
                self.errors.append(
                    f"{task.instance_id}: offline optimum: a covering path was not proven "
                    "optimal, so the offline cost is not used as a lower bound"
                )
        except Exception as exc:
            self.errors.append(f"{task.instance_id}: offline optimum: {_message(exc)}")
        lower = max(
            (v for v in (offline_bound, solver_lb) if not math.isnan(v)), default=math.nan
        )
        base = {
            "instance": task.instance_id,
            "n_nodes": inst.n_nodes,
            "support_size": len(inst.support),
            "n_objects": inst.n_objects,
            "lower_bound": lower,
            "optimum": optimum,
            "seed": self.s.seed,
        }
        out = []
        for spec in task.policies:
            name = spec.name if isinstance(spec, Policy) else spec
            try:
                row = self.policy_row(spec, offline_ev)
                row["status"] = status
            except Exception as exc:
                self.errors.append(f"{task.instance_id}: policy {name!r}: {_message(exc)}")
                row = _failed_row(name, self.s.method)
            cost = row["expected_cost"]
            row.update(
                gap_to_optimum=_gap(cost, optimum),
                gap_to_lower_bound=_gap(cost, lower),
                ratio_to_offline=_ratio(cost, offline),
            )
            out.append({**base, **row})
        return TaskResult(task.instance_id, _versioned(out), self.errors)

    def policy_row(self, spec: str | Policy, offline_ev: Any) -> dict[str, Any]:
        name = spec.name if isinstance(spec, Policy) else spec
        if name == OFFLINE and offline_ev is not None and not isinstance(spec, Policy):
            ev, timed_dt, wall = offline_ev
        elif name == OPTIMAL and not isinstance(spec, Policy):
            ev, timed_dt, wall = self.optimal_evaluation()
        else:
            ev, timed_dt, wall = self.evaluate_policy(get(spec))
        return {
            "policy": name,
            "method": ev.method,
            "expected_cost": float(ev.expected_cost),
            "ci95_low": float(ev.ci95_low),
            "ci95_high": float(ev.ci95_high),
            "decision_time_s": timed_dt,
            "solve_time_s": wall,
        }

    def optimal_evaluation(self) -> tuple[Any, float, float]:
        """The ``optimal`` row: the solver's policy, evaluated like every other policy."""
        if self.solved is None:
            raise ShOptError("the exact solver gave no policy (see its error)")
        ev, dt, wall = self.evaluate_policy(self.solved.policy)
        return ev, dt, wall + self.solve_time


def _failed_row(name: str, method: str) -> dict[str, Any]:
    nan = math.nan
    return {
        "policy": name,
        "method": "exact" if method == "auto" else method,
        "expected_cost": nan,
        "ci95_low": nan,
        "ci95_high": nan,
        "decision_time_s": nan,
        "solve_time_s": nan,
        "status": "failed",
    }


def _versioned(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    from .. import __version__

    for row in rows:
        row["sh_opt_version"] = __version__
    return rows


def run_task(task: Task) -> TaskResult:
    """Run one task (the function every executor maps over the tasks)."""
    source = task.source
    if isinstance(source, Instance):
        instance = source
    else:
        from ..formats import read_instance

        try:
            instance = read_instance(source)
        except (ShOptError, OSError, ValueError) as exc:
            msg = str(exc) if str(source) in str(exc) else f"{source}: {exc}"
            return TaskResult(task.instance_id, input_error=msg)
    return _Run(task, instance).rows()
