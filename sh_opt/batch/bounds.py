"""The lower bounds of one batch task, within its time limit.

``lower_bound`` of a row is the largest of the bounds the run computed on its instance:

``offline``
    the expected offline (perfect-information) optimum, the clairvoyant ``offline-optimal``
    policy's expected cost, enumerated over every arrangement: certified. Tried where the
    instance has at most 200,000 arrangements and the run's method is not monte-carlo.
``offline-sampled``
    otherwise (or when the enumeration did not finish in its time), its sample mean over the
    run's ``n_hunts`` hunts (the very hunts the policies meet, so Monte-Carlo gaps to it are
    paired): an estimate. If the time runs out first, the mean over the hunts done (at
    least 2), reported.
the stand-alone bound
    with ``bound="best"``, :func:`sh_opt.exact.bound` where the installed sh_opt has it
    (:func:`standalone_bound` is the one hook), under its own method name.
``solver``
    the exact solver's certified bound (or proved optimum), if ``optimal`` runs (in the task).

Time: ``time_limit`` is shared by the bounds and the solver. The bounds get all of it when the
solver does not run and half of it when it does (the solver gets what they leave); within the
bounds, the offline bound gets half when a stand-alone bound follows. An ``offline-optimal``
row asked for by the run is a policy evaluation like any other (not cut by ``time_limit``), and
its value is then the offline bound. A covering path not proven optimal (a TPP covering solve
stopped at its limit) makes the offline cost no bound (reported; the ratio keeps it).
"""

from __future__ import annotations

import math
import time
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..instance import Instance
from ..policies.base import Policy, get
from .task import OFFLINE, Settings, _message, _Timed

__all__ = ["Bounds", "compute_bounds", "standalone_bound", "MAX_ARRANGEMENTS"]

MAX_ARRANGEMENTS = 200_000
"""Largest number of arrangements the offline bound enumerates exactly."""


@dataclass
class Bounds:
    """The bounds of one instance.

    Attributes
    ----------
    offline
        Expected offline optimum (exact or sampled; NaN if not computed): the ratio's
        denominator.
    lower_bound, method
        The largest bound and its ``bound_method`` name (NaN and ``None`` without a bound).
    time_s
        Wall time spent on the bounds (NaN if none was computed).
    messages
        What went wrong (failures).
    notes
        What was cut short by the time limit (not failures).
    """

    offline: float = math.nan
    lower_bound: float = math.nan
    method: str | None = None
    time_s: float = math.nan
    messages: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)

    def offer(self, value: float, method: str) -> None:
        """Keep ``value`` if it is the largest bound so far."""
        if not math.isnan(value) and (math.isnan(self.lower_bound) or value > self.lower_bound):
            self.lower_bound, self.method = float(value), method


class _OutOfTime(BaseException):
    """Raised inside an evaluation to stop it at its deadline (not an Exception, so that no
    ``except Exception`` on the way mistakes it for a policy's error)."""


class _Deadline(Policy):
    """A clairvoyant policy that stops the evaluation at ``deadline`` (checked per hunt)."""

    def __init__(self, inner: Policy, deadline: float) -> None:
        self.inner_ = inner
        self.name = inner.name  # type: ignore[misc]
        self.clairvoyant = inner.clairvoyant  # type: ignore[misc]
        self.deterministic = inner.deterministic  # type: ignore[misc]
        self.deadline_ = deadline

    def prepare(self, instance: Instance, rng: np.random.Generator | None = None) -> None:
        super().prepare(instance, rng)
        self.inner_.prepare(instance, rng)

    def reveal(self, arrangement: tuple[int, ...]) -> None:
        if time.perf_counter() > self.deadline_:
            raise _OutOfTime
        self.inner_.reveal(arrangement)

    def choose(self, belief: Any) -> int:
        return self.inner_.choose(belief)

    def info(self) -> dict[str, Any]:
        return self.inner_.info()


def _standalone_fn() -> Any:
    """:func:`sh_opt.exact.bound` where this sh_opt has it, else ``None``."""
    from .. import exact

    fn = getattr(exact, "bound", None)
    if fn is not None and not callable(fn):  # a module of that name: its function
        fn = getattr(fn, "bound", None)
    return fn if callable(fn) else None


def standalone_bound(instance: Instance, time_limit: float | None,
                     movement: str) -> tuple[float, str] | None:
    """``(lower bound, method)`` of :func:`sh_opt.exact.bound`, or ``None`` where this sh_opt
    has no stand-alone bound (the one place the batch calls it)."""
    fn = _standalone_fn()
    if fn is None:
        return None
    res = fn(instance, time_limit=time_limit, movement=movement)
    value = float(res.lower_bound)
    if math.isnan(value) or str(getattr(res, "status", "")) == "failed":
        return None
    return value, str(res.method)


def _certified(policy: Policy) -> bool:
    return policy.info().get("optimal") is not False


def _exact_offline(inst: Instance, s: Settings, end: float | None) -> tuple[float, Policy] | None:
    """The enumerated offline optimum, or ``None`` if it did not finish by ``end``."""
    from ..exact import evaluate

    inner = get(OFFLINE)
    policy: Policy = inner if end is None else _Deadline(inner, end)
    try:
        ev = evaluate(inst, policy, s.movement, method="exact",
                      max_arrangements=MAX_ARRANGEMENTS, distribution=False)
    except _OutOfTime:
        return None
    return float(ev.expected_cost), inner


class _Sample:
    """The offline optimum on the run's hunts, simulated chunk by chunk until a deadline."""

    def __init__(self, inst: Instance, s: Settings, seed: int) -> None:
        from ..simulate import sample_arrangements

        self.inst, self.s = inst, s
        self.arr = sample_arrangements(inst, s.n_hunts, seed)
        self.timed = _Timed(get(OFFLINE))
        self.costs: list[np.ndarray] = []
        self.done = 0
        self.spent = 0.0

    def run(self, end: float | None, at_most: int | None = None) -> None:
        """Simulate more hunts until ``end`` (once 2 are done), all, or ``at_most`` more."""
        from ..simulate import simulate

        chunk = 8
        stop = len(self.arr) if at_most is None else min(len(self.arr), self.done + at_most)
        while self.done < stop:
            if end is not None and self.done >= 2 and time.perf_counter() >= end:
                break
            part = self.arr[self.done:min(stop, self.done + chunk)]
            t0 = time.perf_counter()
            frame = simulate(self.inst, [self.timed], arrangements=part,
                             movement=self.s.movement)
            self.spent += time.perf_counter() - t0
            self.costs.append(frame["cost"].to_numpy(dtype=float))
            self.done += len(part)
            # the next chunk takes about a quarter second (or what is left), so the deadline
            # is overrun by little even on a loaded machine
            left = 0.25 if end is None else min(0.25, max(0.0, end - time.perf_counter()))
            chunk = int(min(4096, max(1, left / max(self.per_hunt_s, 1e-9))))

    @property
    def mean(self) -> float:
        return float(np.concatenate(self.costs).mean())

    @property
    def per_hunt_s(self) -> float:
        return self.spent / max(1, self.done)


def compute_bounds(
    inst: Instance,
    s: Settings,
    seed: int,
    deadline: float | None,
    *,
    share: float = 1.0,
    offline_ev: Any = None,
    offline_time: float | None = None,
    standalone: bool = True,
) -> Bounds:
    """The bounds of one instance (see the module docstring).

    Parameters
    ----------
    inst, s, seed
        The instance, the run's settings and the task's seed.
    deadline
        ``time.perf_counter()`` value by which the bounds and the solver must be done.
    share
        Fraction of the time left that the bounds may use (the solver gets the rest).
    offline_ev, offline_time
        The evaluation of a requested ``offline-optimal`` row (then reused as the bound).
    standalone
        Whether to run the stand-alone bound (with ``bound="best"``). The task turns it off
        when the exact solver runs on the instance: the stand-alone bound's search is the
        solver's own, so it would do the same work twice for a bound no tighter.
    """
    out = Bounds()
    t0 = time.perf_counter()
    end = None if deadline is None else t0 + share * max(0.0, deadline - t0)
    spent = 0.0
    if offline_ev is not None:
        out.offline = float(offline_ev.expected_cost)
        out.offer(out.offline, "offline" if offline_ev.method == "exact" else "offline-sampled")
        spent += offline_time or 0.0
    elif s.bound != "none":
        alone = s.bound == "offline" or not standalone or _standalone_fn() is None
        off_end = end if (end is None or alone) else t0 + 0.5 * (end - t0)
        try:
            policy = None
            sample = None
            if s.method != "monte-carlo" and inst.n_arrangements <= MAX_ARRANGEMENTS:
                if off_end is not None:
                    # a few sampled hunts tell what one arrangement costs: enumerate only
                    # where all of them fit in the time (else keep sampling)
                    sample = _Sample(inst, s, seed)
                    sample.run(off_end, at_most=8)
                    fits = (inst.n_arrangements * sample.per_hunt_s
                            <= 0.8 * (off_end - time.perf_counter()))
                else:
                    fits = True
                got = _exact_offline(inst, s, off_end) if fits else None
                if got is not None:
                    out.offline, policy = got
                    method = "offline"
                elif fits:
                    out.notes.append("offline bound: the enumeration did not finish within "
                                     "its time; sampled instead")
            if policy is None:
                sample = sample or _Sample(inst, s, seed)
                sample.run(off_end)
                out.offline, method, policy = sample.mean, "offline-sampled", sample.timed.inner_
                if sample.done < s.n_hunts:
                    out.notes.append(
                        f"offline bound: time limit reached after {sample.done} of "
                        f"{s.n_hunts} hunts; the bound is their mean"
                    )
            if _certified(policy):
                out.offer(out.offline, method)
            else:
                out.messages.append("offline optimum: a covering path was not proven optimal, "
                                    "so the offline cost is not used as a lower bound")
        except Exception as exc:
            out.messages.append(f"offline optimum: {_message(exc)}")
    if s.bound == "best" and standalone:
        t1 = time.perf_counter()
        limit = None if end is None else max(0.0, end - t1)
        try:
            got = standalone_bound(inst, limit, s.movement)
        except Exception as exc:
            out.messages.append(f"stand-alone bound: {_message(exc)}")
            got = None
        if got is not None:
            out.offer(*got)
    if out.method is not None or not math.isnan(out.offline) or s.bound != "none":
        out.time_s = spent + (time.perf_counter() - t0)
    return out
