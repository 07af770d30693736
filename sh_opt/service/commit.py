"""Group commit: many proof uploads share one transaction and one fsync.

Every acknowledged proof must be on disk (file and row) before its answer goes out. On
SQLite with ``synchronous=FULL`` each commit costs an fsync of the WAL (about 4 ms here, more
on a busy disk) and commits are serialised, which would cap uploads near 1 / fsync. A single
writer thread therefore takes every upload waiting in its queue (up to ``max_batch``), runs
each in its own SAVEPOINT (one upload's refusal rolls back only its own part), fsyncs the
folders its jobs name (the upload path names none: each upload has fsync'd its file and its
folder itself, in parallel, before queueing), commits once, and only then resolves each
upload's future — so an answer still follows its commit, and under load 8 robots cost one
fsync instead of eight. An upload that is alone in the queue is committed at once, unless
other uploads have *announced* themselves (:meth:`GroupCommitter.incoming`: their pictures are
being fsync'd and their jobs will be queued in a moment): then the writer lingers up to
``linger_s`` (default 2 ms) for them, as PostgreSQL's ``commit_delay`` does when
``commit_siblings`` transactions are active. Without it a lightly loaded server commits nearly
every upload alone, one WAL fsync each, and 8 robots were slower on an idle machine (about
195 proofs/s) than on a busy one, where the queue fills by itself. The wait is bounded per
batch, and only taken while an announced upload has not been queued yet.
"""

from __future__ import annotations

import asyncio
import concurrent.futures
import queue
import threading
import time
from collections.abc import Callable, Iterable, Iterator
from contextlib import contextmanager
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
    linger_s
        Longest wait of one batch for announced jobs (``0``: never wait).
    """

    def __init__(self, db: Any, max_batch: int = 64, linger_s: float = 0.002) -> None:
        if not 0 <= linger_s <= 1:
            raise ValueError(f"linger_s={linger_s!r} not understood; expected 0 to 1 seconds")
        self.db = db
        self.max_batch = max_batch
        self.linger_s = linger_s
        self._incoming = 0
        self._incoming_lock = threading.Lock()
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

    @contextmanager
    def incoming(self) -> Iterator[None]:
        """Announce a job that will be submitted right after the block ends (its picture is
        fsync'd inside it): a batch being formed meanwhile may wait up to ``linger_s`` for
        it. Submit with no ``await`` between the block's end and :meth:`submit`."""
        with self._incoming_lock:
            self._incoming += 1
        try:
            yield
        finally:
            with self._incoming_lock:
                self._incoming -= 1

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
            deadline = time.monotonic() + self.linger_s
            while len(batch) < self.max_batch:
                try:
                    nxt = self._queue.get_nowait()
                except queue.Empty:
                    left = deadline - time.monotonic()
                    if self._incoming == 0 or left <= 0:
                        break
                    try:
                        nxt = self._queue.get(timeout=left)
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
