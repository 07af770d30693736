"""Fixtures of the hunt-service tests: one database per test, on SQLite and on PostgreSQL.

``service_settings`` is parametrized over ``sqlite`` and ``postgresql``, so every test that
uses it (directly or through ``app`` / ``client``) runs on both. PostgreSQL is a throw-away
server started once per test session with ``initdb`` / ``pg_ctl`` in a temporary folder on a
free port (as root — CI runs as root and initdb refuses root — it runs as the ``postgres`` or
``nobody`` user through ``setpriv``), each test getting a fresh database copied from a
migrated template. ``SH_OPT_TEST_PG_URL`` (e.g. ``postgresql://me@127.0.0.1:5432/postgres``)
uses an existing server instead. PostgreSQL tests are skipped only when no ``initdb`` exists.
"""

from __future__ import annotations

import glob
import itertools
import os
import pwd
import shutil
import socket
import subprocess
import tempfile
from collections.abc import Iterator
from pathlib import Path

import pytest

pytest.importorskip("fastapi")

from sh_opt.service.config import Settings  # noqa: E402

from ._svc import make_token  # noqa: E402

PG_USER = "shopt"
_counter = itertools.count()


def free_port() -> int:
    """A TCP port on 127.0.0.1 that was free a moment ago."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def _pg_bin(name: str) -> str | None:
    found = shutil.which(name)
    if found:
        return found
    hits = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"))
    return hits[-1] if hits else None


def _as_user() -> list[str]:
    """Command prefix that drops root (initdb and postgres refuse to run as root)."""
    if os.geteuid() != 0:
        return []
    for name in ("postgres", "nobody"):
        try:
            pw = pwd.getpwnam(name)
        except KeyError:
            continue
        return ["setpriv", f"--reuid={pw.pw_uid}", f"--regid={pw.pw_gid}", "--clear-groups"]
    raise RuntimeError("running as root and neither user 'postgres' nor 'nobody' exists")


class PgServer:
    """A throw-away PostgreSQL cluster (``initdb`` + ``pg_ctl``) in a temporary folder."""

    def __init__(self) -> None:
        self.initdb = _pg_bin("initdb")
        self.pg_ctl = _pg_bin("pg_ctl")
        self.dir = Path(tempfile.mkdtemp(prefix="sh-opt-pg-"))
        self.data = self.dir / "data"
        self.port = free_port()
        self.prefix = _as_user()

    def start(self) -> None:
        if self.prefix:  # the unprivileged user must own the folder
            uid = int(self.prefix[1].split("=")[1])
            gid = int(self.prefix[2].split("=")[1])
            os.chown(self.dir, uid, gid)
        run = lambda *a: subprocess.run([*self.prefix, *a], check=True, capture_output=True,  # noqa: E731
                                        timeout=60, cwd=self.dir)
        run(self.initdb, "-D", str(self.data), "-A", "trust", "-U", PG_USER, "-E", "UTF8",
            "--no-sync")
        opts = (f"-p {self.port} -k {self.dir} -c listen_addresses=127.0.0.1 -c fsync=off "
                "-c max_connections=300 -c synchronous_commit=off -c full_page_writes=off")
        run(self.pg_ctl, "-D", str(self.data), "-o", opts, "-l", str(self.dir / "log"), "-w",
            "-t", "30", "start")

    def stop(self) -> None:
        subprocess.run([*self.prefix, self.pg_ctl, "-D", str(self.data), "-m", "immediate",
                        "stop"], capture_output=True, timeout=60, cwd=self.dir)
        shutil.rmtree(self.dir, ignore_errors=True)

    @property
    def url(self) -> str:
        return f"postgresql://{PG_USER}@127.0.0.1:{self.port}/postgres"


class PgDatabases:
    """Fresh databases on one server, each a copy of a migrated template."""

    def __init__(self, url: str) -> None:
        import psycopg

        self.base = url
        self.conn = psycopg.connect(url, autocommit=True)
        self.template = f"sh_opt_tmpl_{os.getpid()}"
        self.conn.execute(f'DROP DATABASE IF EXISTS "{self.template}"')
        self.conn.execute(f'CREATE DATABASE "{self.template}"')
        from sh_opt.service.db import Database, migrate

        db = Database(Settings(data_dir=Path("."), db_url=self._url(self.template)).url)
        migrate(db)
        db.dispose()

    def _url(self, name: str) -> str:
        return self.base.rsplit("/", 1)[0] + "/" + name

    def new(self, migrated: bool = True) -> str:
        name = f"sh_opt_t{os.getpid()}_{next(_counter)}"
        tmpl = f' TEMPLATE "{self.template}"' if migrated else " TEMPLATE template0"
        self.conn.execute(f'CREATE DATABASE "{name}"{tmpl}')
        return self._url(name)


@pytest.fixture(scope="session")
def pg_databases() -> Iterator[PgDatabases | None]:
    """The PostgreSQL database factory (``None`` without initdb)."""
    url = os.environ.get("SH_OPT_TEST_PG_URL")
    server = None
    if not url:
        if _pg_bin("initdb") is None or _pg_bin("pg_ctl") is None:
            yield None
            return
        server = PgServer()
        server.start()
        url = server.url
    dbs = PgDatabases(url)
    try:
        yield dbs
    finally:
        dbs.conn.close()
        if server is not None:
            server.stop()


@pytest.fixture(params=["sqlite", "postgresql"])
def db_kind(request: pytest.FixtureRequest) -> str:
    """``sqlite`` or ``postgresql``: every service test runs on both."""
    return request.param


@pytest.fixture
def db_url(db_kind: str, request: pytest.FixtureRequest) -> str | None:
    """A fresh, migrated database URL (``None`` = SQLite in the data folder)."""
    if db_kind == "sqlite":
        return None
    dbs = request.getfixturevalue("pg_databases")
    if dbs is None:
        pytest.skip("PostgreSQL tests need initdb and pg_ctl (on PATH or under "
                    "/usr/lib/postgresql/*/bin); neither was found")
    return dbs.new()


@pytest.fixture
def service_settings(tmp_path: Path, db_url: str | None) -> Settings:
    """Settings of a service with its own data folder and database."""
    return Settings(data_dir=tmp_path / "data", db_url=db_url)


@pytest.fixture
def app(service_settings: Settings):
    """The app without the web pages (they have their own tests)."""
    from sh_opt.service.app import create_app

    app = create_app(service_settings, pages=False)
    yield app
    app.state.db.dispose()


@pytest.fixture
def client(app):
    """An in-process HTTP client of ``app``."""
    from fastapi.testclient import TestClient

    with TestClient(app) as c:
        yield c


@pytest.fixture
def tokens(app) -> dict[str, str]:
    """Tokens of an admin, a verifier and two robots (r1, r2)."""
    return {"admin": make_token(app, "ada", "admin"),
            "verifier": make_token(app, "vera", "verifier"),
            "r1": make_token(app, "r1", "robot"),
            "r2": make_token(app, "r2", "robot")}


@pytest.fixture(scope="session", params=["sqlite", "postgresql"])
def live_server(request: pytest.FixtureRequest, tmp_path_factory: pytest.TempPathFactory):
    """A real server subprocess per database kind, shared by the tests that need one (it
    takes seconds to start on a loaded machine); tests use their own names in it."""
    from ._svc import LiveServer

    db = None
    if request.param == "postgresql":
        dbs = request.getfixturevalue("pg_databases")
        if dbs is None:
            pytest.skip("PostgreSQL tests need initdb and pg_ctl (on PATH or under "
                        "/usr/lib/postgresql/*/bin); neither was found")
        db = dbs.new()
    server = LiveServer(tmp_path_factory.mktemp(f"live-{request.param}") / "data", db).start()
    yield server
    server.stop()


@pytest.fixture
def uniq() -> str:
    """A prefix that makes user and robot names unique in a shared server."""
    return f"t{next(_counter)}-"
