"""The application factory of the hunt service."""

from __future__ import annotations

import importlib.util
import json
import os
import secrets
from contextlib import asynccontextmanager
from pathlib import Path
from typing import Any

from .config import Settings
from .db import Database, migrate

__all__ = ["create_app", "load_secret", "load_sample_lab", "SAMPLE_LAB"]

SAMPLE_LAB = Path(__file__).parent / "data" / "lab.json"
"""The paper's lab (``instances/paper/lab.json``), shipped with the package."""


def load_secret(data_dir: Path) -> bytes:
    """The server secret (CSRF signatures) in ``data_dir/secret.key``, created on first use."""
    path = Path(data_dir) / "secret.key"
    try:
        fd = os.open(path, os.O_WRONLY | os.O_CREAT | os.O_EXCL, 0o600)
    except FileExistsError:
        return path.read_bytes()
    with os.fdopen(fd, "wb") as f:
        f.write(secrets.token_bytes(32))
        f.flush()
        os.fsync(f.fileno())
    return path.read_bytes()


def load_sample_lab(db: Database) -> int:
    """Add the paper's lab as the environment ``lab`` unless one of that name exists.

    Returns its id.
    """
    from sqlalchemy import select

    from . import services as sv
    from .models import Environment

    with db.session() as s:
        env = s.scalars(select(Environment).where(Environment.name == "lab")).first()
        if env is None:
            env = sv.create_environment(s, json.loads(SAMPLE_LAB.read_text()), name="lab")
        return env.id


def create_app(settings: Settings, *, database: Database | None = None,
               pages: bool = True) -> Any:
    """The FastAPI app: migrations run, ``/api`` mounted, then the web pages if present.

    Parameters
    ----------
    settings
        Where the data lives and the limits.
    database
        An open :class:`Database` to use instead of opening ``settings.url``.
    pages
        Install the web pages (``sh_opt.service.web.install``) if that package exists.
    """
    from fastapi import FastAPI

    from .. import __version__
    from . import api
    from .commit import GroupCommitter
    from .csrf import CSRFCookieMiddleware
    from .errors import install_handlers
    from .security import RateLimiter

    settings.data_dir.mkdir(parents=True, exist_ok=True)
    db = database or Database(settings.url)
    migrate(db)

    committer = GroupCommitter(db)

    @asynccontextmanager
    async def lifespan(app: Any):
        yield
        committer.close()
        db.dispose()

    app = FastAPI(title="sh_opt hunt service", version=__version__, lifespan=lifespan,
                  redoc_url=None,
                  description="Compose scavenger hunts, download them to robots, upload and "
                  "verify proofs; verified finds become the priors (see sh_opt/service/README.md).")
    app.state.settings = settings
    app.state.db = db
    app.state.committer = committer
    app.state.secret = load_secret(settings.data_dir)
    app.state.login_limiter = RateLimiter(settings.login_attempts_per_minute, 60.0)
    install_handlers(app)
    app.include_router(api.router)

    @app.get("/health", tags=["service"])
    def health() -> dict[str, str]:
        """Liveness: ``{"status": "ok"}`` (no authentication)."""
        return {"status": "ok"}

    app.add_middleware(CSRFCookieMiddleware, secure=settings.secure_cookies)
    if pages and importlib.util.find_spec(f"{__package__}.web") is not None:
        from .web import install

        install(app)
    return app
