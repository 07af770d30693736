"""Where batch tasks run: in worker processes on this machine, or on a Dask cluster.

An executor maps a picklable top-level function over tasks and yields ``(index, outcome)``
pairs as the tasks finish, in any order. The outcome is the function's result, or a
:class:`TaskCrash` when the task did not return: it raised, its worker process died (a
segfault, ``os._exit``, a ``kill -9``, the kernel's out-of-memory killer) or it passed its
time limit. A crash is that task's alone: the other tasks go on. Results never depend on the
executor: every task carries everything it needs, including how to derive its random stream
(from the run's base seed and the instance's content), so the order of execution cannot
change a number.

``local`` (default)
    a pool of ``jobs`` worker processes supervised by this process (``isolation="process"``):
    each worker runs under an address-space limit (``RLIMIT_AS``: an allocation beyond it is a
    MemoryError inside that task), a task running longer than its time limit has its worker
    killed and replaced, a worker that dies is replaced. Workers are started with ``fork``
    where the platform has it (they inherit the imported modules and compiled kernels; the
    run is single-threaded when it forks) and live for the whole run, so numba compiles once
    per worker. ``isolation="none"`` runs the tasks in this process (``jobs=1``; exceptions
    are still caught per task; no limits).
``dask``
    the optional extra ``sh_opt[dask]`` (``dask[distributed]``, imported only here and only
    when asked for): connect to a running scheduler by ``address``, or start a
    :class:`distributed.LocalCluster` with ``jobs`` single-threaded workers (with the memory
    limit per worker). A task whose worker dies is retried by Dask, then reported as a crash
    (``KilledWorker``); the per-task time limit is not enforced there.
"""

from __future__ import annotations

import multiprocessing as mp
import os
import signal
import sys
import threading
import time
from collections import deque
from collections.abc import Callable, Iterator, Sequence
from dataclasses import dataclass
from typing import Any

__all__ = ["EXECUTORS", "Executor", "LocalExecutor", "DaskExecutor", "TaskCrash",
           "make_executor"]

EXECUTORS = ("local", "dask")


@dataclass(frozen=True)
class TaskCrash:
    """A task that did not return a result, and why."""

    message: str


def describe(exc: BaseException) -> str:
    """An exception as one line (``Type: message``)."""
    from ..errors import ShOptError

    text = str(exc)
    if isinstance(exc, ShOptError):
        return text
    return f"{type(exc).__name__}: {text}" if text else type(exc).__name__


class Executor:
    """Base class: ``map_unordered(fn, tasks)`` yields ``(index, outcome)``."""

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
    """End this worker once the run (process ``run``) or the process that started the worker
    is gone; after a ``kill -9`` of the run the workers would otherwise wait forever."""
    parent = os.getppid()

    def watch() -> None:
        while os.getppid() == parent and _running(run):
            time.sleep(0.5)
        os._exit(1)

    threading.Thread(target=watch, name="sh-opt-parent-watch", daemon=True).start()
    if sys.platform.startswith("linux") and parent == run:
        try:  # and let the kernel kill it with its parent, even inside a long compiled call
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(1, signal.SIGKILL)  # PR_SET_PDEATHSIG
        except (OSError, AttributeError):  # pragma: no cover
            pass


def _address_space() -> int:
    """This process's virtual address space in bytes (0 where /proc is not available)."""
    try:
        with open("/proc/self/statm") as f:
            return int(f.read().split()[0]) * os.sysconf("SC_PAGE_SIZE")
    except (OSError, ValueError, IndexError):
        return 0


def _worker_main(conn: Any, memory_limit: int | None, run: int,
                 close_fds: Sequence[int]) -> None:
    """One worker: run the ``(index, function, task)`` sent on ``conn`` one after the other,
    answer each with ``(index, ok, result or message)``."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the run's to handle
    for fd in close_fds:  # the run's journal (its lock must not outlive the run in a worker)
        try:
            os.close(fd)
        except OSError:
            pass
    _exit_with_run(run)
    if memory_limit:
        import resource

        # the limit is what a task may add to what this worker already holds: a worker
        # forked from a large process (a notebook, a test session) inherits its mappings
        limit = _address_space() + memory_limit
        _, hard = resource.getrlimit(resource.RLIMIT_AS)
        soft = limit if hard == resource.RLIM_INFINITY else min(limit, hard)
        resource.setrlimit(resource.RLIMIT_AS, (soft, hard))
    while True:
        try:
            msg = conn.recv()
        except (EOFError, OSError):
            return
        if msg is None:
            return
        index, fn, task = msg
        try:
            answer = (index, True, fn(task))
        except BaseException as exc:  # MemoryError, RecursionError, SystemExit ... all reported
            answer = (index, False, describe(exc) + _memory_hint(exc, memory_limit))
        try:
            conn.send(answer)
        except Exception as exc:  # an unpicklable or too large result
            conn.send((index, False, f"its result could not be sent back: {describe(exc)}"))


def _memory_hint(exc: BaseException, memory_limit: int | None) -> str:
    if not isinstance(exc, MemoryError) or not memory_limit:
        return ""
    return (f" (the worker's memory limit is {memory_limit / (1 << 30):.3g} GiB: "
            "--task-memory, task_memory=)")


def _death(exitcode: int | None) -> str:
    if exitcode is None:
        return "it did not answer"
    if exitcode < 0:
        try:
            name = signal.Signals(-exitcode).name
        except ValueError:  # pragma: no cover
            name = f"signal {-exitcode}"
        hint = " (the kernel's out-of-memory killer sends it too)" if name == "SIGKILL" else ""
        return f"killed by {name}{hint}"
    return f"exit code {exitcode}"


class _Worker:
    def __init__(self, ctx: Any, memory_limit: int | None, close_fds: Sequence[int]) -> None:
        self.conn, child = ctx.Pipe()
        fds = tuple(close_fds) if ctx.get_start_method() == "fork" else ()
        self.proc = ctx.Process(target=_worker_main, name="sh-opt-worker", daemon=True,
                                args=(child, memory_limit, os.getpid(), fds))
        self.proc.start()
        child.close()
        self.current: tuple[int, float] | None = None  # (task index, start time)

    def stop(self, kill: bool = False) -> None:
        if kill:
            self.proc.kill()
        else:
            try:
                self.conn.send(None)
            except (OSError, ValueError):
                pass
        self.proc.join(timeout=5)
        if self.proc.is_alive():  # pragma: no cover - a worker that ignores its end
            self.proc.kill()
            self.proc.join(timeout=5)
        self.conn.close()


class LocalExecutor(Executor):
    """Tasks in supervised local worker processes (or in this process).

    Parameters
    ----------
    jobs
        Number of worker processes.
    isolation
        ``"process"`` (default) or ``"none"`` (in this process; ``jobs=1``).
    memory_limit
        Address-space limit of each worker in bytes (``None``: none).
    time_limit
        Wall-time limit of one task in seconds (``None``: none); its worker is killed beyond.
    start_method
        ``multiprocessing`` start method (default ``fork`` where available, else the
        platform's default).
    """

    name = "local"

    def __init__(self, jobs: int = 1, *, isolation: str = "process",
                 memory_limit: int | None = None, time_limit: float | None = None,
                 start_method: str | None = None) -> None:
        if isinstance(jobs, bool) or not isinstance(jobs, int) or jobs < 1:
            raise ValueError(f"jobs must be a positive integer, got {jobs!r}")
        if isolation not in ("process", "none"):
            raise ValueError(f"unknown isolation {isolation!r}; expected process or none")
        if isolation == "none" and jobs > 1:
            raise ValueError("isolation 'none' runs in this process: it needs jobs=1")
        self.jobs = jobs
        self.isolation = isolation
        self.memory_limit = memory_limit
        self.time_limit = time_limit
        if start_method is None:
            start_method = "fork" if "fork" in mp.get_all_start_methods() else None
        self._ctx = mp.get_context(start_method)
        self._workers: list[_Worker] = []  # they live for the executor's life
        #: file descriptors a worker started by ``fork`` closes first (the run's journal)
        self.close_fds: list[int] = []

    def map_unordered(
        self, fn: Callable[[Any], Any], tasks: Sequence[Any]
    ) -> Iterator[tuple[int, Any]]:
        if self.isolation == "none":
            for i, task in enumerate(tasks):
                try:
                    yield i, fn(task)
                except Exception as exc:  # one task's failure is that task's
                    yield i, TaskCrash(describe(exc))
            return
        yield from self._supervised(fn, list(tasks))


    def _supervised(self, fn: Callable[[Any], Any], tasks: list[Any]) -> Iterator[tuple[int, Any]]:
        from multiprocessing.connection import wait

        pending = deque(enumerate(tasks))
        busy: list[_Worker] = []
        idle = [w for w in self._workers if w.proc.is_alive()]
        self._workers = list(idle)
        try:
            while pending or busy:
                while pending and (idle or len(self._workers) < self.jobs):
                    w = idle.pop() if idle else self._spawn()
                    index, task = pending.popleft()
                    try:
                        w.conn.send((index, fn, task))
                    except Exception as exc:  # an unpicklable task, or a dead worker
                        yield index, TaskCrash(f"the task could not be sent to a worker: "
                                               f"{describe(exc)}")
                        self._replace(w)
                        continue
                    w.current = (index, time.monotonic())
                    busy.append(w)
                if not busy:
                    continue
                timeout = None
                if self.time_limit is not None:
                    now = time.monotonic()
                    timeout = max(0.0, min(w.current[1] + self.time_limit - now
                                           for w in busy))
                ready = set(wait([w.conn for w in busy] + [w.proc.sentinel for w in busy],
                                 timeout))
                for w in list(busy):
                    index, started = w.current
                    answer = None
                    if w.conn in ready or w.proc.sentinel in ready:
                        try:
                            if w.conn.poll():
                                answer = w.conn.recv()
                        except (EOFError, OSError):
                            answer = None
                    if answer is not None:
                        _, ok, payload = answer
                        w.current = None
                        busy.remove(w)
                        idle.append(w)
                        yield index, (payload if ok else TaskCrash(payload))
                    elif not w.proc.is_alive():
                        w.proc.join()
                        busy.remove(w)
                        self._replace(w)
                        yield index, TaskCrash(
                            f"its worker process died ({_death(w.proc.exitcode)})")
                    elif (self.time_limit is not None
                          and time.monotonic() - started >= self.time_limit):
                        busy.remove(w)
                        w.stop(kill=True)
                        self._replace(w)
                        yield index, TaskCrash(
                            f"task time limit of {self.time_limit:g} s reached: its worker "
                            "was stopped (--task-time-limit)")
        finally:
            if busy:  # interrupted: the unfinished tasks' workers are ended
                for w in busy:
                    w.stop(kill=True)
                    self._replace(w)

    def _spawn(self) -> _Worker:
        w = _Worker(self._ctx, self.memory_limit, self.close_fds)
        self._workers.append(w)
        return w

    def _replace(self, w: _Worker) -> None:
        if w in self._workers:
            self._workers.remove(w)
        if w.proc.is_alive():
            w.stop(kill=True)

    def _shutdown(self) -> None:
        for w in self._workers:
            w.stop()
        self._workers = []

    def close(self) -> None:
        self._shutdown()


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
    memory_limit
        Memory limit of each started worker in bytes (``None``: Dask's default).

    Raises
    ------
    ImportError
        If ``dask[distributed]`` is not installed (``pip install 'sh_opt[dask]'``).
    """

    name = "dask"

    def __init__(self, address: str | None = None, jobs: int = 1, processes: bool = True,
                 memory_limit: int | None = None):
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
                memory_limit=memory_limit if memory_limit else "auto",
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
            for fut in self._distributed.as_completed(futures):
                if fut.status == "error":
                    yield index[fut.key], TaskCrash(describe(fut.exception()))
                else:
                    yield index[fut.key], fut.result()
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
    kind: str = "local", *, jobs: int = 1, scheduler: str | None = None, processes: bool = True,
    isolation: str = "process", memory_limit: int | None = None,
    time_limit: float | None = None,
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
        return LocalExecutor(jobs, isolation=isolation, memory_limit=memory_limit,
                             time_limit=time_limit)
    if kind == "dask":
        try:
            return DaskExecutor(scheduler, jobs=jobs, processes=processes,
                                memory_limit=memory_limit)
        except ImportError as exc:  # a usage problem of this environment, not a crash
            raise ValueError(str(exc)) from exc
    raise ValueError(f"unknown executor {kind!r}; expected one of {', '.join(EXECUTORS)}")
