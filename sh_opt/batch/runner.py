"""Batch solving: every policy on every instance, as one tidy frame (``sh_opt.run_batch``).

:func:`run_batch` is the library front door and what ``sh-opt batch`` calls; it takes one
:class:`~sh_opt.batch.config.BatchConfig` (or keyword overrides of it) and returns a
:class:`BatchResult` whose frame has exactly the columns of :mod:`sh_opt.batch.schema`.
:func:`solve_many` is its deprecated spelling (it returns the frame only).

A run goes in two phases, both on the executor (so a bad file can fail only its own task):

1. *identify*: read every input, hash its canonical form (:func:`~sh_opt.batch.task.
   instance_hash`). Inputs with the same content are one instance (computed once, reported);
   stored rows are looked up by content, so a file under another path is found, and a
   file whose content changed has its old rows replaced (reported).
2. *compute*: one task per instance runs every policy not stored yet
   (:mod:`sh_opt.batch.task`); rows go to a :class:`~sh_opt.batch.store.ResultStore` as tasks
   finish, so an interrupted run resumes where it stopped.

Failures and skips: an input that cannot be read, a policy that raises, a task whose worker
dies or passes a limit are *failures* (messages, ``failed`` rows; ``sh-opt batch`` exits 1);
a policy that declares in ``prepare`` that it does not fit an instance (``bayes-open-loop``
beyond its ``max_nodes``) is *skipped* there: reported, no row, not a failure. So the
README's ``sh-opt batch instances/generated --policy all`` runs every policy where it can and
exits 0; a summary compares policies only over the instances every compared policy has a row
for (:func:`common_instances`).
"""

from __future__ import annotations

import glob
import os
import sys
import warnings
from collections.abc import Iterable, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd

from ..instance import Instance
from ..policies.base import Policy, get, resolve_specs
from . import schema
from .config import BatchConfig
from .executors import TaskCrash, make_executor
from .store import ResultStore
from .task import (
    OPTIMAL,
    Identity,
    Settings,
    Task,
    _warm_up,
    failed_rows,
    identify,
    instance_hash,
    run_task,
)

__all__ = [
    "BatchResult", "run_batch", "solve_many", "expand_inputs", "policy_names", "policy_specs",
    "common_instances", "BatchInterrupted",
]

Source = tuple[str, "str | Instance"]
Key = tuple[str, str, int]


@dataclass
class BatchResult:
    """The outcome of a batch run.

    Attributes
    ----------
    frame
        One row per distinct instance x policy of this run (schema columns), in input x policy
        order (skipped policies have no row).
    failures
        One message per failed input (unreadable file: no rows), failed policy (a row with
        status ``"failed"``) or crashed task (its rows failed).
    skipped
        One message per policy that does not fit an instance (no row; not a failure).
    notes
        Other things worth saying: duplicates found, stale rows replaced, a torn journal line.
    n_tasks
        Instances computed by this run (the others were already in the results file).
    n_resumed
        Rows of this run that were already stored and not computed again.
    n_stored
        Rows in the results file after the run (``None`` without ``out``).
    """

    frame: pd.DataFrame
    failures: list[str] = field(default_factory=list)
    skipped: list[str] = field(default_factory=list)
    notes: list[str] = field(default_factory=list)
    n_tasks: int = 0
    n_resumed: int = 0
    n_stored: int | None = None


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
    in-memory instances -> ``([(label, path or instance)], [error messages])``.

    The label of a file is its path as given or found (posix form); of an in-memory
    instance, its name (``instance-<i>`` if it has none). Repeated paths are kept once (the
    same content under two paths is found later, by its hash).

    Raises
    ------
    ValueError
        If two different in-memory instances have the same label.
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
    return resolve_specs(policies)


def policy_names(policies: str | Policy | Iterable[str | Policy]) -> list[str]:
    """Registry names of :func:`policy_specs`."""
    return [p.name if isinstance(p, Policy) else p for p in policy_specs(policies)]


def _params(spec: str | Policy) -> dict[str, Any]:
    """A policy's settings as plain JSON (what the store compares)."""
    import json

    params = (spec if isinstance(spec, Policy) else get(spec)).get_params()
    return json.loads(json.dumps(params, sort_keys=True, default=repr))


def common_instances(frame: pd.DataFrame, policies: Sequence[str] | None = None) -> pd.DataFrame:
    """The rows of the instances on which every policy (of ``policies``, default every
    policy in the frame) has a row that did not fail: the set over which policy means are
    comparable. ``df.attrs["n_instances"]`` / ``["n_left_out"]`` say how many were kept / not.

    >>> df = pd.DataFrame({"instance_hash": ["a", "a", "b"], "policy": ["p", "q", "p"],
    ...                    "status": ["feasible"] * 3})
    >>> common_instances(df).instance_hash.tolist()
    ['a', 'a']
    """
    pols = list(dict.fromkeys(frame["policy"])) if policies is None else list(policies)
    ok = frame[(frame["status"] != "failed") & frame["policy"].isin(pols)]
    counts = ok.groupby("instance_hash")["policy"].nunique()
    keep = set(counts.index[counts == len(pols)])
    out = frame[frame["instance_hash"].isin(keep) & frame["policy"].isin(pols)].copy()
    out.attrs["n_instances"] = len(keep)
    out.attrs["n_left_out"] = frame["instance_hash"].nunique() - len(keep)
    return out


def run_batch(
    paths: Iterable[str | os.PathLike[str] | Instance] | str | os.PathLike[str] | Instance,
    policies: str | Policy | Iterable[str | Policy] = "all",
    config: BatchConfig | None = None,
    **overrides: Any,
) -> BatchResult:
    """Evaluate policies on many instances: one row per instance x policy (x seed).

    Parameters
    ----------
    paths
        Instance files, folders (searched recursively), globs, or :class:`~sh_opt.Instance`
        objects (one or many).
    policies
        Registry names, ``"all"`` (every registered policy but the reference ones), or policy
        objects with their own settings. Asking for ``"optimal"`` also runs the exact solver,
        which fills ``optimum`` and ``gap_to_optimum`` for every policy.
    config
        The run's :class:`~sh_opt.batch.config.BatchConfig` (default: the defaults).
    **overrides
        Fields of the configuration to replace (``n_hunts=200, jobs=2, out="r.parquet"``).

    Returns
    -------
    BatchResult
        The frame, the failures, the skipped policies and how much was computed or resumed.

    Raises
    ------
    ValueError
        For a bad setting, unknown policy or executor, a results file made with other
        settings, a damaged journal (the message says ``--restart``) or a read-only output.

    Examples
    --------
    >>> import sh_opt
    >>> inst = sh_opt.Instance.from_matrix([[0, 2], [2, 0]], {"mug": {"1": 1.0}}, name="two")
    >>> res = sh_opt.run_batch([inst], ["proximity"])
    >>> res.frame[["instance", "policy", "status", "expected_cost"]].to_dict("records")
    [{'instance': 'two', 'policy': 'proximity', 'status': 'feasible', 'expected_cost': 2.0}]
    """
    cfg = BatchConfig.from_overrides(config, **overrides)
    if isinstance(paths, (str, os.PathLike, Instance)):
        paths = [paths]
    settings = Settings.of(cfg)
    specs = policy_specs(policies)
    names = [p.name if isinstance(p, Policy) else p for p in specs]
    sources, failures = expand_inputs(paths)
    if not sources and not failures:
        raise ValueError("no instance given")
    result = BatchResult(schema.empty_frame(), failures)
    try:
        rows, store = _run(cfg, settings, specs, names, sources, result)
    except KeyboardInterrupt as exc:
        raise BatchInterrupted(result.n_stored, cfg.out) from exc
    order = result.frame.attrs.pop("order", [])
    frame = store.frame(order) if store is not None else schema.to_frame(rows)
    result.frame = _ordered(frame, order)
    return result


class BatchInterrupted(KeyboardInterrupt):
    """Ctrl-C during a batch run; ``str()`` says what was kept and how to resume."""

    def __init__(self, n_stored: int | None, out: Any) -> None:
        self.n_stored = n_stored
        self.out = out
        if out is None:
            text = "interrupted (no --out: nothing was kept)"
        elif n_stored is None:
            text = (f"interrupted before the results file {os.fspath(out)} was opened; "
                    "nothing was changed there")
        else:
            text = (f"interrupted: {n_stored} row(s) are kept in {os.fspath(out)}; run the "
                    "same command again to resume (finished rows are not recomputed)")
        super().__init__(text)


def _run(cfg, settings, specs, names, sources, result) -> tuple[list[dict], Any]:
    # the executor first: a bad --jobs or scheduler is refused before any file is written
    with make_executor(cfg.executor, jobs=cfg.jobs, scheduler=cfg.scheduler,
                       isolation=cfg.isolation, memory_limit=cfg.memory_limit,
                       time_limit=cfg.task_time_limit) as ex:
        if OPTIMAL in names and cfg.executor == "local" and cfg.isolation == "process":
            # compiled once here, inherited by every forked worker (else each compiles)
            from ..exact.solve import solve

            _warm_up(solve)
        idents = _identify(ex, sources, result)
        store = None
        if cfg.out is not None:
            stored = {**settings.to_dict(), "solve": OPTIMAL in names,
                      "policies": {n: _params(s) for n, s in zip(names, specs, strict=True)}}
            stored.pop("seed")  # part of each row's key: runs with other seeds share a file
            store = ResultStore(cfg.out, stored, restart=cfg.restart)
            if store.torn_lines:
                result.notes.append(
                    f"{store.journal_path}: a torn last line (a run killed while writing it) "
                    "was dropped; its task runs again")
            if hasattr(ex, "close_fds") and store.fileno is not None:
                ex.close_fds.append(store.fileno)
        try:
            rows = _compute(ex, cfg, settings, specs, names, sources, idents, store, result)
        finally:
            if store is not None:
                store.close(order=result.frame.attrs.get("order"))
                result.n_stored = len(store)
    return rows, store


def _identify(ex: Any, sources: list[Source], result: BatchResult) -> dict[str, Identity]:
    """Phase 1: every input's content hash (files read on the executor)."""
    idents: dict[str, Identity] = {}
    files = []
    for label, src in sources:
        if isinstance(src, Instance):
            idents[label] = Identity(label, instance_hash(src), src.n_nodes, len(src.support),
                                     src.n_objects)
        else:
            files.append((label, src))
    for i, outcome in ex.map_unordered(identify, files):
        label = files[i][0]
        if isinstance(outcome, TaskCrash):
            outcome = Identity(label, error=f"{label}: {outcome.message}")
        idents[label] = outcome
    for label, _ in sources:
        if idents[label].error is not None:
            result.failures.append(idents[label].error)
    return idents


def _compute(ex, cfg, settings, specs, names, sources, idents, store, result) -> list[dict]:
    """Phase 2: a task per distinct content with the policies not stored yet."""
    first: dict[str, str] = {}  # content hash -> the label it runs under
    current: dict[str, str] = {}
    for label, _ in sources:
        ident = idents[label]
        if ident.error is not None:
            continue
        current[label] = ident.instance_hash
        if ident.instance_hash in first:
            result.notes.append(f"{label}: same content as {first[ident.instance_hash]} "
                                "(computed and stored once)")
        else:
            first[ident.instance_hash] = label
    if store is not None:
        result.notes.extend(store.replace_stale(current))
    done = store.done if store is not None else frozenset()
    seed = settings.seed
    order: list[Key] = []
    tasks: list[Task] = []
    solve = OPTIMAL in names
    for label, src in sources:
        h = current.get(label)
        if h is None or first[h] != label:
            continue
        order += [(h, n, seed) for n in names]
        todo = tuple(s for n, s in zip(names, specs, strict=True) if (h, n, seed) not in done)
        if todo:
            tasks.append(Task(label, src, h, todo, solve, settings))
        if store is not None and len(todo) < len(names):
            stored_as = store.label_of(h)
            if stored_as is not None and stored_as != label:
                result.notes.append(f"{label}: found in {store.path} as {stored_as} (same "
                                    "content; not computed again)")
    result.n_tasks = len(tasks)
    result.n_resumed = len(order) - sum(len(t.policies) for t in tasks)
    result.frame.attrs["order"] = order
    rows: list[dict] = []
    bar = _progress(len(tasks), cfg.progress, result.n_resumed)
    spent_bound = 0.0
    try:
        for i, outcome in ex.map_unordered(run_task, tasks):
            task = tasks[i]
            if isinstance(outcome, TaskCrash):
                outcome = failed_rows(task, idents[task.label], outcome.message)
            if outcome.input_error is not None:
                result.failures.append(outcome.input_error)
            result.failures.extend(outcome.errors)
            result.skipped.extend(outcome.skipped)
            result.notes.extend(outcome.notes)
            if store is not None:
                store.add(outcome.rows)
            rows.extend(outcome.rows)
            if outcome.rows and outcome.rows[0]["bound_time_s"] == outcome.rows[0][
                    "bound_time_s"]:  # not NaN
                spent_bound += float(outcome.rows[0]["bound_time_s"])
            bar.update(1)
            post = {"bounds": f"{spent_bound:.1f}s"}
            if result.failures:
                post["failed"] = len(result.failures)
            if result.skipped:
                post["skipped"] = len(result.skipped)
            bar.set_postfix(post, refresh=False)
    except KeyboardInterrupt:
        result.frame.attrs["interrupted"] = True
        raise
    finally:
        bar.close()
    return rows


def _ordered(frame: pd.DataFrame, order: Sequence[Key]) -> pd.DataFrame:
    """The rows whose key is in ``order``, in that order."""
    rank = {k: i for i, k in enumerate(order)}
    keys = zip(frame["instance_hash"], frame["policy"], frame["seed"].astype(int), strict=True)
    ranked = sorted((rank[k], i) for i, k in enumerate(keys) if k in rank)
    return frame.iloc[[i for _, i in ranked]].reset_index(drop=True)


def _progress(total: int, enabled: bool, resumed: int):
    from tqdm.auto import tqdm

    desc = "batch" if not resumed else f"batch (resumed {resumed} rows)"
    return tqdm(total=total, desc=desc, unit="instance", file=sys.stderr, disable=not enabled,
                dynamic_ncols=True, mininterval=0.5)


def solve_many(
    paths_or_instances: Iterable[str | os.PathLike[str] | Instance] | str | Instance,
    policies: str | Policy | Iterable[str | Policy] = "all",
    config: BatchConfig | None = None,
    **overrides: Any,
) -> pd.DataFrame:
    """Deprecated spelling of :func:`run_batch` (kept for one release): the frame only.

    ``df.attrs["failures"]`` and ``df.attrs["skipped"]`` list what failed or was skipped
    (failures also as one warning). ``hunts=`` is read as ``n_hunts=``.
    """
    warnings.warn("sh_opt.solve_many is deprecated; use sh_opt.run_batch (its .frame is this "
                  "frame)", DeprecationWarning, stacklevel=2)
    result = run_batch(paths_or_instances, policies, config, **overrides)
    if result.failures:
        warnings.warn(
            f"{len(result.failures)} failure(s): " + "; ".join(result.failures), stacklevel=2
        )
    result.frame.attrs["failures"] = list(result.failures)
    result.frame.attrs["skipped"] = list(result.skipped)
    return result.frame
