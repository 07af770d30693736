"""One batch task: every requested policy on one instance, as rows of the result schema.

A task is self-contained and picklable (it names its file, or carries its instance), so any
executor can run it anywhere. Its random stream is derived from the run's base seed and the
instance's *content* (:func:`instance_hash`), never from the order in which tasks run or the
file's path; and every policy of the task meets the same simulated hunts (common random
numbers), so the gaps between policies are paired.

Per instance the task

1. prepares every policy it has to run; a policy whose ``prepare`` raises
   :class:`~sh_opt.errors.PolicyError` declares that it does not fit the instance
   (``bayes-open-loop`` beyond its ``max_nodes``): it is *skipped* (reported, no row), which is
   not a failure;
2. computes the bounds within ``time_limit`` (:mod:`sh_opt.batch.bounds`): the expected
   offline optimum and, with ``bound="best"``, the stand-alone bound;
3. if ``optimal`` is asked for, runs the exact solver (:func:`sh_opt.solve`) on the time the
   bounds left (at least half of ``time_limit``), for its optimum or certified bound;
4. evaluates each policy (:func:`sh_opt.exact.evaluate`, ``method`` exact, monte-carlo or
   auto) with its mean decision time and wall time.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import asdict, dataclass, field
from typing import Any

import numpy as np

from ..errors import PolicyError, ShOptError
from ..hunt import policy_rng
from ..instance import Instance
from ..policies.base import Policy, get
from ..status import SolveStatus
from .config import MAX_STATES, BatchConfig

__all__ = ["Settings", "Task", "TaskResult", "Identity", "run_task", "identify", "task_seed",
           "instance_hash", "failed_rows", "OFFLINE", "OPTIMAL", "MAX_STATES"]

OFFLINE = "offline-optimal"
OPTIMAL = "optimal"

#: The default configuration, whose number-deciding fields are :class:`Settings`' defaults.
_DEFAULT = BatchConfig()


@dataclass(frozen=True)
class Settings:
    """The settings of a run that decide its numbers: the projection of a
    :class:`BatchConfig` on :meth:`BatchConfig.settings` and the seed, with the same defaults
    (taken from :data:`_DEFAULT`, never repeated here) and the same checks."""

    method: str = _DEFAULT.method
    n_hunts: int = _DEFAULT.n_hunts
    seed: int = _DEFAULT.seed
    movement: str = _DEFAULT.movement
    time_limit: float | None = _DEFAULT.time_limit
    max_states: int = _DEFAULT.max_states
    bound: str = _DEFAULT.bound

    def __post_init__(self) -> None:
        BatchConfig(**{k: v for k, v in asdict(self).items()})  # the same checks

    @classmethod
    def of(cls, config: BatchConfig) -> Settings:
        """The number-deciding part of a configuration."""
        return cls(seed=config.seed, **config.settings())

    def to_dict(self) -> dict[str, Any]:
        """Plain settings."""
        return asdict(self)


@dataclass(frozen=True)
class Identity:
    """What the run learns of an input before it schedules it: its content hash and size, or
    why it cannot be read."""

    label: str
    instance_hash: str | None = None
    n_nodes: int = 0
    support_size: int = 0
    n_objects: int = 0
    error: str | None = None


@dataclass(frozen=True)
class Task:
    """Policies to run on one instance."""

    label: str
    source: str | Instance
    instance_hash: str
    policies: tuple[str | Policy, ...]
    solve: bool
    settings: Settings


@dataclass
class TaskResult:
    """What a task produced: its rows, its failures (rows with status ``"failed"``), the
    policies it skipped (no rows), or an input error (the instance could not be read), and
    notes (a bound cut short by the time limit)."""

    label: str
    rows: list[dict[str, Any]] = field(default_factory=list)
    errors: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    input_error: str | None = None
    notes: list[str] = field(default_factory=list)


def instance_hash(instance: Instance) -> str:
    """SHA-256 (hex) of the instance's canonical form: ``to_dict()`` without ``name``, as JSON
    with sorted keys (a name, like a path, is a label).

    >>> a = Instance.from_matrix([[0, 1], [1, 0]], {"m": {"1": 1.0}}, name="a")
    >>> instance_hash(a) == instance_hash(a.replace(name="b"))
    True
    """
    data = instance.to_dict()
    data.pop("name", None)
    text = json.dumps(data, sort_keys=True, separators=(",", ":"), allow_nan=True)
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def _read(source: str | Instance) -> Instance:
    if isinstance(source, Instance):
        return source
    from ..formats import read_instance

    return read_instance(source)


def _read_error(source: str, exc: BaseException) -> str:
    text = _message(exc)
    return text if str(source) in text else f"{source}: {text}"


def identify(item: tuple[str, str | Instance]) -> Identity:
    """Read an input and return its :class:`Identity` (never raises for a bad input)."""
    label, source = item
    try:
        inst = _read(source)
        return Identity(label, instance_hash(inst), inst.n_nodes, len(inst.support),
                        inst.n_objects)
    except Exception as exc:  # any failure of one input is that input's (MemoryError too)
        return Identity(label, error=_read_error(label, exc))


def task_seed(base_seed: int, key: str) -> int:
    """The 64-bit seed of a task: a function of the run's base seed and the task's key (the
    instance hash) only.

    >>> task_seed(0, "ab") == task_seed(0, "ab") != task_seed(1, "ab")
    True
    """
    digest = int.from_bytes(hashlib.sha256(key.encode("utf-8")).digest()[:8], "little")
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
        # a policy already prepared for this instance (by the task, or the solver's
        # `optimal`) is not redone
        if getattr(self.inner_, "instance_", None) is not instance:
            self.inner_.prepare(instance, rng)

    def reveal(self, arrangement: tuple[int, ...]) -> None:
        self.inner_.reveal(arrangement)

    def warm_up(self, belief: Any) -> None:
        # the inner policy's one-off set-up (numba compiling) is not a decision: untimed
        self.inner_.warm_up(belief)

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


def _too_slow(policy: Policy, instance: Instance) -> str | None:
    """Why an ``expensive`` policy (``rollout``, ``mcts``) is too slow for ``instance`` with
    its settings, or ``None`` (see :func:`sh_opt.policies.rollout.too_slow`)."""
    if not getattr(policy, "expensive", False):
        return None
    from ..policies.rollout import too_slow

    return too_slow(policy, instance)


def _message(exc: BaseException, policy: str | None = None) -> str:
    """An exception as one line; a policy's own ``policy 'x': `` prefix is not repeated."""
    text = str(exc.args[0]) if isinstance(exc, KeyError) and exc.args else str(exc)
    if not isinstance(exc, ShOptError):
        text = f"{type(exc).__name__}: {text}" if text else type(exc).__name__
    if policy is not None:
        prefix = f"policy {policy!r}: "
        text = text[len(prefix):] if text.startswith(prefix) else text
    return text


def solve_value(res: Any) -> float:
    """The solver's expected cost."""
    return float(res.expected_cost)


class _Run:
    """The state of one task while it runs."""

    def __init__(self, task: Task, instance: Instance) -> None:
        from ..exact import evaluate

        self.task = task
        self.inst = instance
        self.s = task.settings
        self.evaluate = evaluate
        self.seed = task_seed(self.s.seed, task.instance_hash)
        self.solved: Any = None  # the solver's result, if the run solves
        self.solve_time = math.nan
        self.solver_skipped = False
        self.errors: list[str] = []
        self.skipped: list[str] = []
        self.notes: list[str] = []

    def evaluate_policy(self, timed: _Timed) -> tuple[Any, float, float]:
        """(evaluation, mean decision time, wall time) of one prepared policy."""
        t0 = time.perf_counter()
        ev = self.evaluate(
            self.inst, timed, self.s.movement, method=self.s.method,
            max_states=self.s.max_states, n_hunts=self.s.n_hunts, seed=self.seed,
        )
        return ev, timed.mean_decision_s, time.perf_counter() - t0

    def prepare(self, spec: str | Policy) -> tuple[_Timed | None, float]:
        """The policy prepared on the instance (timed), or ``None`` if it declared that it
        does not fit (skipped); other errors propagate."""
        timed = _Timed(get(spec))
        slow = _too_slow(timed.inner_, self.inst)
        if slow:
            self.skipped.append(f"{self.task.label}: policy {timed.name!r} skipped: too slow "
                                f"at this size ({slow}; raise its max_support with "
                                f"--policy-param {timed.name}.max_support=N)")
            return None, 0.0
        t0 = time.perf_counter()
        try:
            timed.prepare(self.inst, policy_rng(self.seed, timed.name))
        except PolicyError as exc:
            self.skipped.append(
                f"{self.task.label}: policy {timed.name!r} skipped: does not fit this "
                f"instance ({_message(exc, timed.name)})"
            )
            return None, 0.0
        return timed, time.perf_counter() - t0

    def solve(self, time_limit: float | None) -> None:
        from ..exact.solve import solve

        t0 = time.perf_counter()
        try:
            self.solved = solve(self.inst, time_limit=time_limit, movement=self.s.movement)
        except PolicyError as exc:  # the solver declares the instance beyond what it handles
            self.solver_skipped = True
            self.skipped.append(f"{self.task.label}: policy {OPTIMAL!r} skipped: does not fit "
                                f"this instance ({_message(exc, OPTIMAL)})")
        except Exception as exc:  # the bound is optional; the optimal row reports the failure
            self.errors.append(f"{self.task.label}: exact solve: {_message(exc)}")
        self.solve_time = time.perf_counter() - t0

    def solver_outcome(self) -> tuple[str, float, float]:
        """(status, optimum, solver lower bound) of the instance."""
        if self.solved is None:
            return SolveStatus.FAILED, math.nan, math.nan
        res = self.solved
        status = SolveStatus(str(getattr(res.status, "value", res.status)))
        lb = float(res.lower_bound)
        if status is SolveStatus.OPTIMAL:
            return status, solve_value(res), lb
        return status, math.nan, lb  # time-limit, state-limit or memory-limit

    def rows(self) -> TaskResult:
        from .bounds import compute_bounds

        inst, task = self.inst, self.task
        if task.solve:
            from ..exact.solve import solve

            _warm_up(solve)  # compilation is no part of any limit or time
        t_start = time.perf_counter()
        limit = self.s.time_limit
        deadline = None if limit is None else t_start + limit
        prepared: dict[str, tuple[_Timed, float]] = {}
        failed: dict[str, str] = {}
        names: list[str] = []
        for spec in task.policies:
            name = spec.name if isinstance(spec, Policy) else spec
            names.append(name)
            if name == OPTIMAL and not isinstance(spec, Policy):
                continue  # the solver's policy
            try:
                timed, prep_s = self.prepare(spec)
            except Exception as exc:
                failed[name] = f"{task.label}: policy {name!r}: {_message(exc, name)}"
                continue
            if timed is not None:
                prepared[name] = (timed, prep_s)
        todo = [n for n in names if n in prepared or n in failed
                or (n == OPTIMAL and task.solve)]
        if not todo:
            return TaskResult(task.label, [], self.errors, self.skipped)
        offline_row = None
        if OFFLINE in prepared:  # a requested row: evaluated in full, and it is the bound too
            try:
                offline_row = self.evaluate_policy(prepared[OFFLINE][0])
            except Exception as exc:
                failed[OFFLINE] = f"{task.label}: policy {OFFLINE!r}: {_message(exc, OFFLINE)}"
        bounds = compute_bounds(
            inst, self.s, self.seed, deadline, share=0.5 if task.solve else 1.0,
            offline_ev=None if offline_row is None else offline_row[0],
            offline_time=None if offline_row is None else offline_row[2],
            standalone=not task.solve,
        )
        self.errors.extend(f"{task.label}: {m}" for m in bounds.messages)
        self.notes.extend(f"{task.label}: {m}" for m in bounds.notes)
        if task.solve:
            remaining = None if deadline is None else max(0.0, deadline - time.perf_counter())
            self.solve(remaining)
        status, optimum, solver_lb = self.solver_outcome() if task.solve else (
            SolveStatus.FEASIBLE, math.nan, math.nan)
        lower, bound_method = bounds.lower_bound, bounds.method
        if not math.isnan(solver_lb) and (math.isnan(lower) or solver_lb >= lower):
            lower, bound_method = solver_lb, "solver"
        base = {
            "instance": task.label,
            "instance_hash": task.instance_hash,
            "n_nodes": inst.n_nodes,
            "support_size": len(inst.support),
            "n_objects": inst.n_objects,
            "lower_bound": lower,
            "bound_method": bound_method,
            "bound_time_s": bounds.time_s,
            "optimum": optimum,
            "seed": self.s.seed,
        }
        out = []
        for name in todo:
            if name == OPTIMAL and self.solver_skipped and name not in prepared:
                continue  # skipped: no row
            try:
                if name in failed:
                    raise _Failed(failed.pop(name))
                if name == OFFLINE and offline_row is not None:
                    row = self.row(name, offline_row, prepared[name][1])
                    row["status"] = SolveStatus.FEASIBLE
                elif name in prepared:
                    timed, prep_s = prepared[name]
                    row = self.row(name, self.evaluate_policy(timed), prep_s)
                    row["status"] = SolveStatus.FEASIBLE
                else:  # optimal
                    row = self.row(name, self.optimal_evaluation(), 0.0)
                    row["status"] = status
            except _Failed as exc:
                self.errors.append(str(exc))
                row = failed_row(name, self.s.method)
            except Exception as exc:
                self.errors.append(f"{task.label}: policy {name!r}: {_message(exc, name)}")
                row = failed_row(name, self.s.method)
            cost = row["expected_cost"]
            row.update(
                gap_to_optimum=_gap(cost, optimum),
                gap_to_lower_bound=_gap(cost, lower),
                ratio_to_offline=_ratio(cost, bounds.offline),
            )
            out.append({**base, **row})
        return TaskResult(task.label, _versioned(out), self.errors, self.skipped,
                          notes=self.notes)

    @staticmethod
    def row(name: str, evaluated: tuple[Any, float, float], prepare_s: float) -> dict[str, Any]:
        ev, timed_dt, wall = evaluated
        return {
            "policy": name,
            "method": ev.method,
            "n_hunts": int(ev.n_hunts or 0) if ev.method == "monte-carlo" else 0,
            "expected_cost": float(ev.expected_cost),
            "ci95_low": float(ev.ci95_low),
            "ci95_high": float(ev.ci95_high),
            "decision_time_s": timed_dt,
            "runtime_s": wall + prepare_s,
        }

    def optimal_evaluation(self) -> tuple[Any, float, float]:
        """The ``optimal`` row: the solver's policy, evaluated like every other policy."""
        if self.solved is None:
            raise ShOptError("the exact solver gave no policy (see its error)")
        ev, dt, wall = self.evaluate_policy(_Timed(self.solved.policy))
        return ev, dt, wall + self.solve_time


class _Failed(Exception):
    """A policy that failed before its row (the message is complete)."""


def failed_row(name: str, method: str) -> dict[str, Any]:
    """The policy part of a failed row (numbers NaN)."""
    nan = math.nan
    return {
        "policy": name,
        "method": "exact" if method == "auto" else method,
        "n_hunts": 0,
        "expected_cost": nan,
        "ci95_low": nan,
        "ci95_high": nan,
        "decision_time_s": nan,
        "runtime_s": nan,
        "status": SolveStatus.FAILED,
    }


def failed_rows(task: Task, identity: Identity, reason: str) -> TaskResult:
    """Failed rows for every policy of a task that did not return (its worker died, was
    killed at a limit, or the task raised)."""
    rows = []
    for spec in task.policies:
        name = spec.name if isinstance(spec, Policy) else spec
        row = {
            "instance": task.label, "instance_hash": task.instance_hash,
            "n_nodes": identity.n_nodes, "support_size": identity.support_size,
            "n_objects": identity.n_objects, "lower_bound": math.nan, "bound_method": None,
            "bound_time_s": math.nan, "optimum": math.nan, "gap_to_optimum": math.nan,
            "gap_to_lower_bound": math.nan, "ratio_to_offline": math.nan,
            "seed": task.settings.seed, **failed_row(name, task.settings.method),
        }
        rows.append(row)
    return TaskResult(task.label, _versioned(rows), [f"{task.label}: {reason}"])


def _versioned(rows: list[dict[str, Any]]) -> list[dict[str, Any]]:
    from .. import __version__

    for row in rows:
        row["sh_opt_version"] = __version__
    return rows


def run_task(task: Task) -> TaskResult:
    """Run one task (the function every executor maps over the tasks)."""
    try:
        instance = _read(task.source)
    except Exception as exc:  # any failure of one input is that input's
        return TaskResult(task.label, input_error=_read_error(task.label, exc))
    got = instance_hash(instance)
    if got != task.instance_hash:
        return TaskResult(task.label, input_error=(
            f"{task.label}: the file changed while the batch ran (content hash {got[:12]}, "
            f"{task.instance_hash[:12]} when the run started); run again to compute it"
        ))
    return _Run(task, instance).rows()
