"""The database: engines, sessions and the migrations run on start.

SQLite (the default, a file in the data folder) runs in WAL mode with ``synchronous=FULL`` (a
commit is on disk before it returns, so an acknowledged proof survives a crash of the process
or the machine), foreign keys on and a busy timeout. Reads and writes use two engines on the
same file: a read transaction is a plain deferred ``BEGIN`` (WAL readers never wait for the
writer), a write transaction starts with ``BEGIN IMMEDIATE``, so it takes the write lock at
its start and waits for it under the busy timeout instead of failing with ``SQLITE_BUSY`` when
its snapshot went stale. Within one process the write transactions on SQLite also take a lock
first: SQLite's busy handler waits by sleeping (up to 100 ms a try), so writers of one server
queueing on the file lock would each lose tens of milliseconds; queueing on a lock they are
woken at once. The busy timeout still covers other processes (``sh-opt token add`` while the
server runs). PostgreSQL (psycopg 3) uses one engine for both and its own row locks.
"""

from __future__ import annotations

import threading
from collections.abc import Callable, Iterator
from contextlib import contextmanager
from pathlib import Path
from typing import Any, TypeVar

from sqlalchemy import create_engine, event
from sqlalchemy.engine import Connection, Engine
from sqlalchemy.orm import Session, sessionmaker

__all__ = ["Database", "migrate", "MIGRATIONS", "BUSY_TIMEOUT_MS"]

MIGRATIONS = Path(__file__).parent / "migrations"
BUSY_TIMEOUT_MS = 30_000
T = TypeVar("T")


def _sqlite_engine(url: str, begin: str) -> Engine:
    engine = create_engine(url, pool_size=16, max_overflow=16,
                           connect_args={"check_same_thread": False, "timeout": 30})

    @event.listens_for(engine, "connect")
    def _connect(dbapi_conn: Any, record: Any) -> None:
        dbapi_conn.isolation_level = None  # we emit BEGIN ourselves (see the module docstring)
        cur = dbapi_conn.cursor()
        cur.execute("PRAGMA journal_mode=WAL")
        cur.execute("PRAGMA synchronous=FULL")
        cur.execute("PRAGMA foreign_keys=ON")
        cur.execute(f"PRAGMA busy_timeout={BUSY_TIMEOUT_MS}")
        cur.close()

    @event.listens_for(engine, "begin")
    def _begin(conn: Any) -> None:
        conn.exec_driver_sql(begin)

    return engine


class Database:
    """Engines and session factories of one database URL.

    Parameters
    ----------
    url
        SQLAlchemy URL (``sqlite:///...`` or ``postgresql+psycopg://...``).
    """

    def __init__(self, url: str) -> None:
        self.url = url
        self.is_sqlite = url.startswith("sqlite")
        if self.is_sqlite:
            path = url.split("///", 1)[1]
            if path and path != ":memory:":
                Path(path).parent.mkdir(parents=True, exist_ok=True)
            self.engine = _sqlite_engine(url, "BEGIN IMMEDIATE")
            self.read_engine = _sqlite_engine(url, "BEGIN")
        else:
            self.engine = create_engine(url, pool_size=16, max_overflow=16, pool_pre_ping=True)
            self.read_engine = self.engine
        self._write_lock = threading.Lock() if self.is_sqlite else None
        self._write = sessionmaker(self.engine, expire_on_commit=False)
        self._read = sessionmaker(self.read_engine, expire_on_commit=False)

    @contextmanager
    def session(self, *, write: bool = True) -> Iterator[Session]:
        """A session that commits when the block ends normally and rolls back otherwise.

        ``write=False`` opens a read transaction (on SQLite it does not take the write lock).
        """
        lock = self._write_lock if write else None
        if lock is not None:  # a Lock, not an RLock: FastAPI may exit in another thread
            lock.acquire()
        s = (self._write if write else self._read)()
        try:
            yield s
            s.commit()
        except BaseException:
            s.rollback()
            raise
        finally:
            s.close()
            if lock is not None:
                lock.release()

    def read(self, fn: Callable[[Connection], T]) -> T:
        """``fn(connection)`` in a read transaction (SQLAlchemy Core; rolled back after)."""
        with self.read_engine.connect() as conn:
            return fn(conn)

    async def aread(self, fn: Callable[[Connection], T]) -> T:
        """:meth:`read` from async code: on SQLite in the event loop itself, else in a thread.

        A WAL read of SQLite never waits for the writer and costs a fraction of a
        millisecond, less than the hop to a worker thread and back (which, while other
        threads hold the GIL, waits for it up to a switch interval each way); a PostgreSQL
        read is a network round trip and goes to a thread.
        """
        if self.is_sqlite:
            return self.read(fn)
        from starlette.concurrency import run_in_threadpool

        return await run_in_threadpool(self.read, fn)

    def dispose(self) -> None:
        """Close every pooled connection."""
        self.engine.dispose()
        if self.read_engine is not self.engine:
            self.read_engine.dispose()


def migrate(db: Database, revision: str = "head") -> None:
    """Bring the database schema to ``revision`` with the Alembic migrations of the package."""
    from alembic import command
    from alembic.config import Config

    cfg = Config()
    cfg.set_main_option("script_location", str(MIGRATIONS))
    cfg.set_main_option("sqlalchemy.url", db.url.replace("%", "%%"))
    with db.engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.upgrade(cfg, revision)
