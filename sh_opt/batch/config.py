"""One configuration of a batch run: :class:`BatchConfig` (what ``run_batch`` takes).

The settings split in two: those that change a number (:meth:`BatchConfig.settings`, stored
with the results file and compared on resume) and those that only say where and how the work
runs (jobs, executor, output, limits of the worker processes, progress bar).

Decisions written down here:

* ``jobs`` is capped at the cores this process may use (``os.sched_getaffinity``) unless
  ``force_jobs``: more workers than cores only share the cores and multiply the memory.
* ``n_hunts`` is at most :data:`MAX_HUNTS` (10 million): the arrangement sample alone is
  ``n_hunts x n_objects`` int64 (0.8 GB at 10 objects), the simulator keeps about 64 bytes per
  hunt and policy on top, and at the simulator's 2-50 microseconds per hunt 10 million hunts
  per policy and instance already take minutes to hours; ``10**12`` is refused at once instead
  of asking numpy for terabytes.
* ``task_memory`` (default :func:`default_task_memory`: three quarters of the physical memory
  shared by the workers, 9 GiB each with 2 jobs on a 24 GiB machine) is the address space
  one task may add to what its worker process holds when it starts (``RLIMIT_AS`` set to
  that plus the worker's own size, so a worker forked from a large process such as a
  notebook or a test session is not starved by what it inherited): an allocation beyond it
  raises MemoryError in that task only (a failed row), instead of the machine swapping or
  the kernel killing the run. The address space counts more than the resident memory
  (numba's compiler and the thread stacks reserve some), so the limit is generous; a worker
  process (numpy, pandas, numba loaded, the solver compiled) holds about 0.7 GiB (measured).
* ``task_time_limit`` (default 3600 s) is the wall time one instance's task may take in its
  worker before the worker is killed and the task's rows are failed rows: far above every
  shipped instance (seconds) and the solver's default 60 s, so only a stuck task meets it.
* ``time_limit`` (default 60 s) bounds the work on the bounds of one instance, the offline
  bound, the stand-alone bound and the exact solver together (see :mod:`sh_opt.batch.task`).
"""

from __future__ import annotations

import math
import os
from dataclasses import asdict, dataclass, fields, replace
from typing import Any

from .. import defaults as _defaults
from ..limits import LimitError

__all__ = ["BatchConfig", "MAX_HUNTS", "MAX_STATES", "BOUNDS", "default_task_memory",
           "available_cores"]

MAX_STATES = _defaults.MAX_STATES
"""Default belief-state limit of one exact evaluation: the one default of every command
(:mod:`sh_opt.defaults`). The evaluator estimates the enumeration before it starts, so an
instance far beyond (TPP-converted hunts of 50 nodes) is refused at once and ``auto``
simulates instead."""

MAX_HUNTS = 10_000_000
"""Largest ``n_hunts`` accepted (see the module docstring)."""

METHODS = ("exact", "monte-carlo", "auto")
BOUNDS = ("best", "offline", "none")
"""``best``: the offline bound and the stand-alone bound (:func:`sh_opt.exact.bound`, where the
installed sh_opt has it), the larger kept; ``offline``: the offline bound only; ``none``: no
bound computed (only the solver's, if ``optimal`` runs)."""
EXECUTORS = ("local", "dask")
ISOLATIONS = ("process", "none")


def available_cores() -> int:
    """Cores this process may run on (its CPU affinity; ``os.cpu_count()`` elsewhere)."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):  # pragma: no cover - not Linux
        return max(1, os.cpu_count() or 1)


def _physical_memory() -> int | None:
    try:
        return os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (AttributeError, OSError, ValueError):  # pragma: no cover - not POSIX
        return None


def default_task_memory(jobs: int = 1) -> int | None:
    """Address-space limit of one worker: 3/4 of the physical memory over ``jobs`` workers."""
    total = _physical_memory()
    if total is None:  # pragma: no cover
        return None
    return int(total * 0.75) // max(1, jobs)


class SettingError(LimitError, ValueError):
    """A setting out of range: the message names the keyword (``n_hunts``) in Python and the
    flag (``--hunts``) on the command line (:class:`sh_opt.limits.LimitError`)."""


def _shown(value: Any) -> str:
    return repr(value).replace("{", "(").replace("}", ")")  # no template field in a value


def _int(name: str, value: Any, low: int, high: int | None = None) -> None:
    if isinstance(value, bool) or not isinstance(value, int) or value < low:
        raise SettingError(f"{{{name}!}} must be an integer >= {low}, got {_shown(value)}")
    if high is not None and value > high:
        raise SettingError(f"{{{name}}} is more than the {high:,} accepted (see "
                           "sh_opt.batch.config)", **{name: value})


def _seconds(name: str, value: Any) -> None:
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not (
        value > 0 and math.isfinite(value)
    ):
        raise SettingError(f"{{{name}!}} must be a positive number of seconds or None, got "
                           f"{_shown(value)}")


@dataclass(frozen=True)
class BatchConfig:
    """Everything a batch run is told besides its instances and policies.

    Attributes
    ----------
    method
        ``"auto"`` (exact where the enumeration fits, else Monte-Carlo), ``"exact"`` or
        ``"monte-carlo"``.
    n_hunts
        Simulated hunts per instance for Monte-Carlo (all policies meet the same hunts);
        2 to :data:`MAX_HUNTS`.
    seed
        Base seed; each instance's stream is derived from it and the instance's content.
    movement
        ``"direct"`` or ``"walk"``.
    time_limit
        Seconds for the bounds and the exact solver of one instance together (``None``: no
        limit).
    max_states
        Limit on the belief states of one exact evaluation.
    bound
        ``"best"``, ``"offline"`` or ``"none"`` (see :data:`BOUNDS`).
    jobs
        Worker processes (local) or LocalCluster workers (dask); at most the available cores
        unless ``force_jobs``.
    force_jobs
        Accept more jobs than cores.
    executor
        ``"local"`` or ``"dask"`` (extra ``sh_opt[dask]``).
    scheduler
        Address of a running Dask scheduler (with ``executor="dask"``).
    isolation
        ``"process"`` (default): local tasks run in worker processes with the limits below, so
        a task that crashes, is killed or exceeds a limit fails alone; ``"none"``: in this
        process (``jobs=1`` only; no limits; for debugging).
    task_memory
        Address-space limit of each worker process in bytes (``None``: the default,
        :func:`default_task_memory`; ``0``: no limit).
    task_time_limit
        Wall-time limit of one task (one instance, all its policies) in seconds; the worker
        is killed beyond it (``None``: no limit).
    out
        Results file (``.parquet`` or ``.csv``), written as tasks finish; a run with the same
        settings resumes from it.
    restart
        Discard what ``out`` and its journal hold and start afresh.
    progress
        Show a progress bar with ETA on stderr.
    """

    method: str = "auto"
    n_hunts: int = _defaults.N_HUNTS
    seed: int = 0
    movement: str = "direct"
    time_limit: float | None = 60.0
    max_states: int = MAX_STATES
    bound: str = "best"
    jobs: int = 1
    force_jobs: bool = False
    executor: str = "local"
    scheduler: str | None = None
    isolation: str = "process"
    task_memory: int | None = None
    task_time_limit: float | None = 3600.0
    out: str | os.PathLike[str] | None = None
    restart: bool = False
    progress: bool = False

    def __post_init__(self) -> None:
        from ..hunt import check_movement

        for name, allowed in (("method", METHODS), ("bound", BOUNDS),
                              ("executor", EXECUTORS), ("isolation", ISOLATIONS)):
            value = getattr(self, name)
            if value not in allowed:
                raise ValueError(
                    f"unknown {name} {value!r}; expected one of {', '.join(allowed)}"
                )
        _int("n_hunts", self.n_hunts, 2, MAX_HUNTS)
        _int("seed", self.seed, 0)
        _int("max_states", self.max_states, 1)
        _int("jobs", self.jobs, 1)
        check_movement(self.movement)
        _seconds("time_limit", self.time_limit)
        _seconds("task_time_limit", self.task_time_limit)
        if self.task_memory is not None:
            _int("task_memory", self.task_memory, 0)
            if 0 < self.task_memory < 256 << 20:
                raise ValueError(f"task_memory = {self.task_memory} bytes is below the 256 MiB "
                                 "a worker process needs to start")
        cores = available_cores()
        if (self.jobs > cores and not self.force_jobs
                and not (self.executor == "dask" and self.scheduler is not None)):
            raise ValueError(
                f"jobs = {self.jobs} is more than the {cores} cores available here; use "
                f"at most {cores} (or force it: force_jobs=True, --force-jobs)"
            )
        if self.isolation == "none" and self.jobs > 1:
            raise ValueError("isolation='none' runs in this process: it needs jobs=1")
        if self.scheduler is not None and self.executor != "dask":
            raise ValueError("--scheduler needs --executor dask")

    @classmethod
    def from_overrides(cls, config: BatchConfig | None = None, **overrides: Any) -> BatchConfig:
        """``config`` (or the defaults) with some fields replaced; ``hunts`` is read as
        ``n_hunts`` (its old name).

        Raises
        ------
        TypeError
            For a keyword that is no setting (the message lists the settings).
        """
        if "hunts" in overrides:
            if "n_hunts" in overrides:
                raise TypeError("give n_hunts or hunts (its old name), not both")
            overrides["n_hunts"] = overrides.pop("hunts")
        known = {f.name for f in fields(cls)}
        unknown = sorted(set(overrides) - known)
        if unknown:
            raise TypeError(
                f"unknown batch setting(s) {unknown}; known: {', '.join(sorted(known))}"
            )
        base = config if config is not None else cls()
        return replace(base, **overrides) if overrides else base

    @property
    def memory_limit(self) -> int | None:
        """The worker's address-space limit in bytes (``None``: none)."""
        if self.task_memory == 0:
            return None
        return self.task_memory if self.task_memory is not None else default_task_memory(
            self.jobs)

    def settings(self) -> dict[str, Any]:
        """The settings that change a number (stored with the results and compared on
        resume); the seed is left out, it is part of each row's key."""
        keep = ("method", "n_hunts", "movement", "time_limit", "max_states", "bound")
        return {k: v for k, v in asdict(self).items() if k in keep}
