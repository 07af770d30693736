"""Group commit: many proof uploads share one transaction and one fsync.

Every acknowledged proof must be on disk (file and row) before its answer goes out. On
SQLite with ``synchronous=FULL`` each commit costs an fsync of the WAL (about 4 ms here, more
on a busy disk) and commits are serialised, which would cap uploads near 1 / fsync. A single
writer thread therefore takes every upload waiting in its queue (up to ``max_batch``), runs
each in its own SAVEPOINT (one upload's refusal rolls back only its own part), fsyncs the
folders its jobs name (the upload path names none: each upload has fsync'd its file and its
folder itself, in parallel, before queueing), commits once, and only then resolves each
upload's future — so an answer still follows its commit, and under load 8 robots cost one
fsync instead of eight. An upload that is alone in the queue is committed at once (no waiting
for a batch to fill).
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import queue
import threading
from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from sqlalchemy.orm import Session

from .storage import fsync_dir

__all__ = ["GroupCommitter"]


class GroupCommitter:
    """A writer thread that commits queued jobs in batches (see the module docstring).

    Parameters
    ----------
    db
        The :class:`~sh_opt.service.db.Database`.
    max_batch
        Most jobs in one transaction.
    """

    def __init__(self, db: Any, max_batch: int = 64) -> None:
        self.db = db
        self.max_batch = max_batch
        self._queue: queue.Queue = queue.Queue()
        self._thread: threading.Thread | None = None
        self._start_lock = threading.Lock()
        self.batches = 0
        self.jobs = 0

    def _ensure_thread(self) -> None:
        with self._start_lock:
            if self._thread is None or not self._thread.is_alive():
                self._thread = threading.Thread(target=self._loop, name="group-commit",
                                                daemon=True)
                self._thread.start()

    def submit(self, fn: Callable[[Session], Any],
               dirs: Iterable[Path] = ()) -> concurrent.futures.Future:
        """Queue ``fn(session)``; the future gets its result once it is committed."""
        fut: concurrent.futures.Future = concurrent.futures.Future()
        self._ensure_thread()
        self._queue.put((fn, tuple(dirs), fut))
        return fut

    async def run(self, fn: Callable[[Session], Any], dirs: Iterable[Path] = ()) -> Any:
        """Await ``fn(session)`` committed (or its exception)."""
        return await asyncio.wrap_future(self.submit(fn, dirs))

    def close(self) -> None:
        """Finish the queued jobs and stop the thread."""
        if self._thread is not None and self._thread.is_alive():
            self._queue.put(None)
            self._thread.join(timeout=30)

    def _loop(self) -> None:
        while True:
            item = self._queue.get()
            if item is None:
                return
            batch = [item]
            stop = False
            while len(batch) < self.max_batch:
                try:
                    nxt = self._queue.get_nowait()
                except queue.Empty:
                    break
                if nxt is None:
                    stop = True
                    break
                batch.append(nxt)
            self._commit(batch)
            if stop:
                return

    def _commit(self, batch: list[tuple[Callable, tuple[Path, ...], Any]]) -> None:
        outcomes: list[tuple[Any, bool, Any]] = []
        try:
            with self.db.session() as s:
                for fn, _, fut in batch:
                    try:
                        with s.begin_nested():
                            outcomes.append((fut, True, fn(s)))
                    except Exception as exc:  # this job's refusal: its savepoint is undone
                        outcomes.append((fut, False, exc))
                for d in sorted({d for ok_dirs in (b[1] for b in batch) for d in ok_dirs}):
                    fsync_dir(d)  # the renames of the new files are durable before the rows
            # committed here, when the session block ends
        except BaseException as exc:  # the commit failed: nothing of the batch is stored
            for _, _, fut in batch:
                if not fut.done():
                    fut.set_exception(exc)
            if not isinstance(exc, Exception):
                raise
            return
        self.batches += 1
        self.jobs += len(batch)
        for fut, ok, value in outcomes:
            if ok:
                fut.set_result(value)
            else:
                fut.set_exception(value)
