"""``sh-opt serve``: run the hunt service (REST API and web pages) on uvicorn.

    sh-opt serve [--data DIR] [--db URL] [--host 127.0.0.1] [--port 8000] [--sample-lab]

The database is the SQLite file ``DIR/service.sqlite3`` unless ``--db postgresql://...`` is
given; proof images go to ``DIR/proofs``. Migrations run on start (an empty database is
fine). ``--sample-lab`` adds the paper's lab as the environment ``lab`` (once). The service
binds the loopback address unless ``--host`` says otherwise. Needs the ``service`` extra.
"""

from __future__ import annotations

import argparse
import sys
from collections.abc import Iterator
from contextlib import contextmanager
from typing import Any

__all__ = ["add_parser", "run", "add_db_options", "add_db_command", "db_session",
           "settings_from", "open_database", "DEFAULT_DATA"]

DEFAULT_DATA = "sh-opt-data"


def add_db_options(p: argparse.ArgumentParser) -> None:
    """``--data DIR`` and ``--db URL``, shared by serve, token and user."""
    p.add_argument("--data", metavar="DIR", default=DEFAULT_DATA,
                   help=f"data folder: SQLite file, proof images, secret (default: "
                        f"./{DEFAULT_DATA})")
    p.add_argument("--db", metavar="URL", default=None,
                   help="database URL instead of SQLite in DIR, e.g. postgresql://user@host/db")


def add_db_command(sub: Any, name: str, help: str) -> argparse.ArgumentParser:
    """A sub-command of ``token`` or ``user`` with the ``--data``/``--db`` options."""
    p = sub.add_parser(name, help=help)
    add_db_options(p)
    return p


@contextmanager
def db_session(args: Any, *, create: bool = True) -> Iterator[Any]:
    """A session on the ``--data``/``--db`` database, for ``token`` and ``user``.

    Commits when the block ends; a refusal of the service (``ApiError``) becomes a
    ``ValueError`` with its message (the CLI's one line on stderr, exit 2); the database is
    closed in every case. ``create=False`` (the commands that only read or revoke) refuses a
    ``--data`` folder without the SQLite file instead of creating an empty one: a mistyped
    folder is an error, not an empty list.
    """
    if not create and not args.db:
        from pathlib import Path

        if not (Path(args.data) / "service.sqlite3").is_file():
            raise FileNotFoundError(f"--data {args.data}: no hunt data there (no "
                                    "service.sqlite3); sh-opt serve or token add creates it")
    db = open_database(args)
    from ..service.errors import ApiError

    try:
        with db.session() as s:
            yield s
    except ApiError as exc:
        raise ValueError(exc.message) from None
    finally:
        db.dispose()


def _service() -> Any:
    try:
        import sh_opt.service.app as app_module
    except ImportError as exc:  # the extra is missing
        raise ValueError(f"the hunt service needs the 'service' extra "
                         f"(pip install 'sh_opt[service]'): {exc}") from None
    return app_module


def settings_from(args: Any, **extra: Any) -> Any:
    """The service :class:`~sh_opt.service.config.Settings` of ``--data``/``--db``."""
    _service()
    from ..service.config import Settings

    return Settings(data_dir=args.data, db_url=args.db, **extra)


def open_database(args: Any) -> Any:
    """The migrated :class:`~sh_opt.service.db.Database` of ``--data``/``--db``."""
    from pathlib import Path

    settings = settings_from(args)
    from ..service.db import Database, migrate

    db = None
    try:  # a URL SQLAlchemy cannot use, or a database that cannot be reached: one line
        db = Database(settings.url)
        migrate(db)
    except Exception as exc:
        if db is not None:
            db.dispose()
        raise ValueError(f"cannot open the database: {type(exc).__name__}: "
                         f"{str(exc).splitlines()[0] if str(exc) else ''}") from None
    Path(settings.data_dir).mkdir(parents=True, exist_ok=True)  # only once the database opened
    return db


def add_parser(subparsers: Any) -> None:
    p = subparsers.add_parser("serve", help="run the hunt service (REST API, web pages)",
                              description=__doc__.split("\n\n", 1)[0].replace("``", ""))
    add_db_options(p)
    p.add_argument("--host", default="127.0.0.1",
                   help="address to bind (default 127.0.0.1: this machine only)")
    p.add_argument("--port", type=int, default=8000, help="TCP port (default 8000)")
    p.add_argument("--sample-lab", action="store_true",
                   help="add the paper's lab as the environment 'lab' (if not there yet)")
    p.add_argument("--max-upload-mb", type=float, default=10.0, metavar="MB",
                   help="largest proof image accepted (default 10 MB)")
    p.add_argument("--secure-cookies", action="store_true",
                   help="mark cookies Secure (when served over HTTPS behind a proxy)")
    p.add_argument("--log-level", default="info",
                   choices=["critical", "error", "warning", "info", "debug"])
    p.set_defaults(run=run)


def run(args: Any) -> int:
    if not 0 < args.port < 65536:
        raise ValueError(f"--port must be 1..65535, got {args.port}")
    if not args.max_upload_mb > 0:
        raise ValueError(f"--max-upload-mb must be positive, got {args.max_upload_mb}")
    app_module = _service()
    import uvicorn

    settings = settings_from(args, max_upload_bytes=int(args.max_upload_mb * 1024 * 1024),
                             secure_cookies=args.secure_cookies)
    db = open_database(args)
    if args.sample_lab:
        env_id = app_module.load_sample_lab(db)
        print(f"sh-opt serve: sample environment 'lab' is environment {env_id}",
              file=sys.stderr)
    app = app_module.create_app(settings, database=db)
    if args.host not in ("127.0.0.1", "localhost", "::1"):
        print(f"sh-opt serve: listening on {args.host}, reachable from other machines",
              file=sys.stderr)
    where = args.db.split("@")[-1] if args.db else str(settings.data_dir)
    print(f"sh-opt serve: http://{args.host}:{args.port}/ (data: {where}); Ctrl-C stops",
          file=sys.stderr, flush=True)
    uvicorn.run(app, host=args.host, port=args.port, log_level=args.log_level,
                access_log=args.log_level == "debug", timeout_graceful_shutdown=5)
    return 0
