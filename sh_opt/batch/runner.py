"""Batch solving: every policy on every instance, as one tidy frame (``sh_opt.solve_many``).

:func:`run_batch` is what ``sh-opt solve`` calls; :func:`solve_many` is the library front door
and returns exactly the same columns (:mod:`sh_opt.batch.schema`). One task per instance runs
every requested policy there (see :mod:`sh_opt.batch.task`); tasks run on an executor
(:mod:`sh_opt.batch.executors`) and their rows go to a :class:`~sh_opt.batch.store.ResultStore`
as they finish, so an interrupted run resumes where it stopped.
"""

from __future__ import annotations

import glob
import os
import sys
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from ..instance import Instance
from ..policies.base import Policy, available, get
from . import schema
from .executors import make_executor
from .store import ResultStore
from .task import MAX_STATES, OPTIMAL, Settings, Task, run_task

__all__ = [
    "BatchResult", "run_batch", "solve_many", "expand_inputs", "policy_names", "policy_specs",
]

Source = tuple[str, "str | Instance"]


@dataclass
class BatchResult:
    """The outcome of a batch run.

    Attributes
    ----------
    frame
        One row per instance x policy of this run (schema columns), in input x policy order.
    failures
        One message per failed input (unreadable file: skipped, no rows) or failed policy
        (a row with status ``"failed"``).
    n_tasks
        Instances computed by this run (the others were already in the results file).
    n_resumed
        Rows of this run that were already stored and not computed again.
    """

    frame: pd.DataFrame
    failures: list[str] = field(default_factory=list)
    n_tasks: int = 0
    n_resumed: int = 0


def _is_glob(text: str) -> bool:
    return any(ch in text for ch in "*?[")


def _instance_files(folder: Path) -> list[Path]:
    from ..formats import formats

    exts = tuple(e for f in formats().values() for e in f.extensions)
    return sorted(
        p for p in folder.rglob("*")
        if p.is_file() and p.name.lower().endswith(exts)
        and not any(part.startswith(".") for part in p.relative_to(folder).parts)
    )


def expand_inputs(
    items: Iterable[str | os.PathLike[str] | Instance],
) -> tuple[list[Source], list[str]]:
    """Files, folders (searched recursively for files of a registered format, leaving out
    hidden files and folders such as ``.git`` or ``.ipynb_checkpoints``), globs and
    in-memory instances -> ``([(instance id, path or instance)], [error messages])``.

    The instance id of a file is its path as given or found (posix form); of an in-memory
    instance, its name (``instance-<i>`` if it has none). Repeated paths are kept once.

    Raises
    ------
    ValueError
        If two different in-memory instances have the same id.
    """
    sources: dict[str, str | Instance] = {}
    errors: list[str] = []
    for i, item in enumerate(items):
        if isinstance(item, Instance):
            key = item.name or f"instance-{i}"
            if key in sources and sources[key] is not item:
                raise ValueError(
                    f"two inputs have the instance id {key!r}; give them distinct names"
                )
            sources[key] = item
            continue
        text = os.fspath(item)
        if _is_glob(text):
            matches = sorted(glob.glob(text, recursive=True))
            paths = [p for m in matches for p in (_instance_files(Path(m)) if Path(m).is_dir()
                                                   else [Path(m)])]
            if not paths:
                errors.append(f"{text}: no file matches")
        elif Path(text).is_dir():
            paths = _instance_files(Path(text))
            if not paths:
                errors.append(f"{text}: folder holds no instance file")
        elif Path(text).exists():
            paths = [Path(text)]
        else:
            errors.append(f"{text}: no such file or folder")
            paths = []
        for p in paths:
            sources.setdefault(p.as_posix(), p.as_posix())
    return list(sources.items()), errors


def policy_specs(policies: str | Policy | Iterable[str | Policy]) -> list[str | Policy]:
    """The policies of a run, checked, in order: registry names (``"all"`` = every registered
    one) stay names; policy objects (settings other than the defaults, e.g. a DQN training
    budget) stay objects and are prepared afresh on each instance.

    Raises
    ------
    KeyError
        For an unknown name (the message lists the known ones).
    ValueError
        If no policy is given, or two policies have the same name.
    """
    if isinstance(policies, (str, Policy)):
        policies = [policies]
    specs: dict[str, str | Policy] = {}
    for p in policies:
        for spec in available() if p == "all" else [p]:
            name = spec.name if isinstance(spec, Policy) else get(spec).name
            if name in specs and (isinstance(spec, Policy) or isinstance(specs[name], Policy)):
                raise ValueError(f"policy {name!r} is given twice")
            specs.setdefault(name, spec)
    if not specs:
        raise ValueError("no policy given")
    return list(specs.values())


def policy_names(policies: str | Policy | Iterable[str | Policy]) -> list[str]:
    """Registry names of :func:`policy_specs`."""
    return [p.name if isinstance(p, Policy) else p for p in policy_specs(policies)]


def run_batch(
    inputs: Iterable[str | os.PathLike[str] | Instance],
    policies: str | Policy | Iterable[str | Policy],
    *,
    method: str = "auto",
    hunts: int = 1000,
    seed: int = 0,
    movement: str = "direct",
    time_limit: float | None = 60.0,
    max_states: int = MAX_STATES,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: bool = False,
) -> BatchResult:
    """Run every policy on every instance; see :func:`solve_many` for the parameters.

    Returns
    -------
    BatchResult
        The frame, the failure messages and how much was computed or resumed.
    """
    settings = Settings(method=method, hunts=hunts, seed=seed, movement=movement,
                        time_limit=time_limit, max_states=max_states)
    specs = policy_specs(policies)
    names = [p.name if isinstance(p, Policy) else p for p in specs]
    sources, failures = expand_inputs(inputs)
    if not sources and not failures:
        raise ValueError("no instance given")
    order = [(iid, p, seed) for iid, _ in sources for p in names]
    # the executor first: a bad --jobs or scheduler is refused before any file is written
    with make_executor(executor, jobs=jobs, scheduler=scheduler) as ex:
        store = None if out is None else _open_store(out, settings, specs, names)
        try:
            done = store.done if store is not None else frozenset()
            tasks = []
            for iid, src in sources:
                todo = tuple(s for n, s in zip(names, specs, strict=True)
                             if (iid, n, seed) not in done)
                if todo:
                    tasks.append(Task(iid, src, todo, OPTIMAL in names, settings))
            n_resumed = len(order) - sum(len(t.policies) for t in tasks)
            rows: list[dict] = []
            bar = _progress(len(tasks), progress, n_resumed)
            try:
                for _, result in ex.map_unordered(run_task, tasks):
                    if result.input_error is not None:
                        failures.append(result.input_error)
                    failures.extend(result.errors)
                    if store is not None:
                        store.add(result.rows)
                    rows.extend(result.rows)
                    bar.update(1)
                    if failures:
                        bar.set_postfix(failed=len(failures), refresh=False)
            finally:
                bar.close()
        finally:
            if store is not None:
                store.close(order=order)
    frame = store.frame(order) if store is not None else schema.to_frame(rows)
    return BatchResult(_ordered(frame, order), failures, len(tasks), n_resumed)


def _open_store(
    out: str | os.PathLike[str], settings: Settings, specs: list[str | Policy], names: list[str]
) -> ResultStore:
    """The results file of a run, keyed on the settings that decide its numbers."""
    # the seed is part of each row's key, so runs with other seeds may share the file
    stored = {k: v for k, v in settings.to_dict().items() if k != "seed"}
    custom = {p.name: repr(p) for p in specs if isinstance(p, Policy)}
    if custom:  # policy objects: their settings decide the numbers too
        stored["policies"] = custom
    return ResultStore(out, {**stored, "solve": OPTIMAL in names})


def _ordered(frame: pd.DataFrame, order: Sequence[tuple[str, str, int]]) -> pd.DataFrame:
    """The rows whose key is in ``order``, in that order."""
    rank = {k: i for i, k in enumerate(order)}
    keys = zip(frame["instance"], frame["policy"], frame["seed"].astype(int), strict=True)
    ranked = sorted((rank[k], i) for i, k in enumerate(keys) if k in rank)
    return frame.iloc[[i for _, i in ranked]].reset_index(drop=True)


def _progress(total: int, enabled: bool, resumed: int):
    from tqdm.auto import tqdm

    desc = "solve" if not resumed else f"solve (resumed {resumed} rows)"
    return tqdm(total=total, desc=desc, unit="instance", file=sys.stderr, disable=not enabled,
                dynamic_ncols=True, mininterval=0.5)


def solve_many(
    paths_or_instances: Iterable[str | os.PathLike[str] | Instance] | str | Instance,
    policies: str | Policy | Iterable[str | Policy] = "all",
    *,
    method: str = "auto",
    hunts: int = 1000,
    seed: int = 0,
    movement: str = "direct",
    time_limit: float | None = 60.0,
    max_states: int = MAX_STATES,
    jobs: int = 1,
    executor: str = "local",
    scheduler: str | None = None,
    out: str | os.PathLike[str] | None = None,
    progress: bool = False,
) -> pd.DataFrame:
    """Evaluate policies on many instances: one row per instance x policy (x seed).

    Parameters
    ----------
    paths_or_instances
        Instance files, folders (searched recursively), globs, or :class:`~sh_opt.Instance`
        objects.
    policies
        Registry names, ``"all"`` (every registered policy but the reference ones), or policy
        objects with their own settings. Asking for ``"optimal"`` also runs the exact solver,
        which fills ``optimum`` and ``gap_to_optimum`` for every policy.
    method
        ``"auto"`` (exact where the enumeration fits, else Monte-Carlo), ``"exact"`` or
        ``"monte-carlo"``.
    hunts
        Simulated hunts per instance for Monte-Carlo (all policies meet the same hunts).
    seed
        Base seed; each instance's stream is derived from it and the instance id.
    movement
        ``"direct"`` or ``"walk"``.
    time_limit
        Time limit of the exact solver per instance (seconds).
    max_states
        Limit on the belief states of one exact evaluation.
    jobs
        Worker processes (local) or LocalCluster workers (dask).
    executor
        ``"local"`` or ``"dask"`` (extra ``sh_opt[dask]``).
    scheduler
        Address of a running Dask scheduler (with ``executor="dask"``).
    out
        Results file (``.parquet`` or ``.csv``), written as tasks finish; a run with the same
        settings resumes from it.
    progress
        Show a progress bar with ETA on stderr.

    Returns
    -------
    pandas.DataFrame
        The columns of :mod:`sh_opt.batch.schema`; ``df.attrs["failures"]`` lists what failed
        (also given as one warning).

    Examples
    --------
    >>> import sh_opt
    >>> inst = sh_opt.Instance.from_matrix([[0, 2], [2, 0]], {"mug": {"1": 1.0}}, name="two")
    >>> df = sh_opt.solve_many([inst], ["proximity"])
    >>> df[["instance", "policy", "method", "expected_cost"]].to_dict("records")
    [{'instance': 'two', 'policy': 'proximity', 'method': 'exact', 'expected_cost': 2.0}]
    """
    if isinstance(paths_or_instances, (str, os.PathLike, Instance)):
        paths_or_instances = [paths_or_instances]
    result = run_batch(
        paths_or_instances, policies, method=method, hunts=hunts, seed=seed, movement=movement,
        time_limit=time_limit, max_states=max_states, jobs=jobs, executor=executor,
        scheduler=scheduler, out=out, progress=progress,
    )
    if result.failures:
        warnings.warn(
            f"{len(result.failures)} failure(s): " + "; ".join(result.failures), stacklevel=2
        )
    result.frame.attrs["failures"] = list(result.failures)
    return result.frame
