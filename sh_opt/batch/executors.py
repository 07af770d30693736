"""Where batch tasks run: in this process, in local worker processes, or on a Dask cluster.

An executor maps a picklable top-level function over tasks and yields ``(index, result)``
pairs as the tasks finish, in any order. Results never depend on the executor: every task
carries everything it needs, including how to derive its random stream (from the run's base
seed and the task's own identity), so the order of execution cannot change a number.

``local`` (default)
    ``jobs=1`` runs the tasks one after the other in this process (nothing to start, the
    fastest for small runs); ``jobs>1`` uses a :class:`concurrent.futures.ProcessPoolExecutor`.
``dask``
    the optional extra ``sh_opt[dask]`` (``dask[distributed]``, imported only here and only
    when asked for): connect to a running scheduler by ``address``, or start a
    :class:`distributed.LocalCluster` with ``jobs`` single-threaded workers.
"""

from __future__ import annotations

import concurrent.futures as cf
import os
import threading
import time
from collections.abc import Callable, Iterator, Sequence
from typing import Any

__all__ = ["EXECUTORS", "Executor", "LocalExecutor", "DaskExecutor", "make_executor"]

EXECUTORS = ("local", "dask")


class Executor:
    """Base class: ``map_unordered(fn, tasks)`` yields ``(index, fn(tasks[index]))``."""

    name = ""

    def map_unordered(
        self, fn: Callable[[Any], Any], tasks: Sequence[Any]
    ) -> Iterator[tuple[int, Any]]:  # pragma: no cover - abstract
        raise NotImplementedError

    def close(self) -> None:
        """Release the workers (and a cluster this executor started)."""

    def __enter__(self) -> Executor:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def _running(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # pragma: no cover - someone else's process: it exists
        pass
    return True


def _exit_with_run(run: int) -> None:
    """Pool initializer: end this worker once the run (process ``run``) or the process that
    started the worker (the run itself, or its forkserver) is gone; after a ``kill -9`` of
    ``sh-opt solve`` the workers would otherwise wait for work forever."""
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent and _running(run):
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="sh-opt-parent-watch", daemon=True).start()


class LocalExecutor(Executor):
    """Tasks in this process (``jobs=1``) or in a pool of ``jobs`` local processes.

    Parameters
    ----------
    jobs
        Number of worker processes; 1 runs in this process.
    """

    name = "local"

    def __init__(self, jobs: int = 1) -> None:
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
        self.jobs = jobs
        self._pool: cf.ProcessPoolExecutor | None = None

    def map_unordered(
        self, fn: Callable[[Any], Any], tasks: Sequence[Any]
    ) -> Iterator[tuple[int, Any]]:
        if self.jobs == 1 or len(tasks) <= 1:
            for i, task in enumerate(tasks):
                yield i, fn(task)
            return
        self._pool = cf.ProcessPoolExecutor(
            max_workers=min(self.jobs, len(tasks)), initializer=_exit_with_run,
            initargs=(os.getpid(),),
        )
        futures = {self._pool.submit(fn, task): i for i, task in enumerate(tasks)}
        try:
            for fut in cf.as_completed(futures):
                yield futures[fut], fut.result()
        finally:
            self.close()

    def close(self) -> None:
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None


class DaskExecutor(Executor):
    """Tasks on a Dask distributed cluster.

    Parameters
    ----------
    address
        Scheduler address (``"tcp://host:8786"``) of a running cluster; ``None`` starts a
        :class:`distributed.LocalCluster` for this run and shuts it down afterwards.
    jobs
        Workers of the started LocalCluster (one thread each).
    processes
        Whether the LocalCluster's workers are processes (default) or threads of this process.

    Raises
    ------
    ImportError
        If ``dask[distributed]`` is not installed (``pip install 'sh_opt[dask]'``).
    """

    name = "dask"

    def __init__(self, address: str | None = None, jobs: int = 1, processes: bool = True):
        try:
            import distributed
        except ImportError as exc:  # pragma: no cover - depends on the environment
            raise ImportError(
                "the dask executor needs dask[distributed]: pip install 'sh_opt[dask]'"
            ) from exc
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
        self._distributed = distributed
        self._cluster = None
        if address is None:
            self._cluster = distributed.LocalCluster(
                n_workers=jobs,
                threads_per_worker=1,
                processes=processes,
                dashboard_address=None,
            )
            self.client = distributed.Client(self._cluster)
        else:
            self.client = distributed.Client(address)

    def map_unordered(
        self, fn: Callable[[Any], Any], tasks: Sequence[Any]
    ) -> Iterator[tuple[int, Any]]:
        if not tasks:
            return
        futures = self.client.map(fn, list(tasks), pure=False)
        index = {f.key: i for i, f in enumerate(futures)}
        try:
            for fut, result in self._distributed.as_completed(futures, with_results=True):
                yield index[fut.key], result
        finally:
            for fut in futures:
                fut.cancel()

    def close(self) -> None:
        if self.client is not None:
            self.client.close()
            self.client = None
        if self._cluster is not None:
            self._cluster.close()
            self._cluster = None


def make_executor(
    kind: str = "local", *, jobs: int = 1, scheduler: str | None = None, processes: bool = True
) -> Executor:
    """An executor by name: ``"local"`` or ``"dask"`` (see the module docstring).

    Raises
    ------
    ValueError
        For an unknown kind, or a scheduler address given to the local executor.
    """
    if kind == "local":
        if scheduler is not None:
            raise ValueError("--scheduler needs --executor dask")
        return LocalExecutor(jobs)
    if kind == "dask":
        try:
            return DaskExecutor(scheduler, jobs=jobs, processes=processes)
        except ImportError as exc:  # a usage problem of this environment, not a crash
            raise ValueError(str(exc)) from exc
    raise ValueError(f"unknown executor {kind!r}; expected one of {', '.join(EXECUTORS)}")
