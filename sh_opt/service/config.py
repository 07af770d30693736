"""Settings of one running service: where the data lives and the limits it enforces."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

__all__ = ["Settings", "DEFAULT_MAX_UPLOAD", "DEFAULT_STRENGTH", "sqlite_url"]

DEFAULT_MAX_UPLOAD = 10 * 1024 * 1024
"""Largest proof image accepted (bytes): 10 MB; a bigger upload is refused with 413."""

DEFAULT_STRENGTH = 2.0
"""Dirichlet prior strength of a new environment (see :mod:`sh_opt.service.knowledge`)."""


def sqlite_url(data_dir: Path) -> str:
    """The SQLAlchemy URL of the SQLite file ``service.sqlite3`` in ``data_dir``."""
    return f"sqlite:///{(Path(data_dir) / 'service.sqlite3').resolve()}"


@dataclass(frozen=True)
class Settings:
    """Configuration of the service.

    Parameters
    ----------
    data_dir
        Folder of the SQLite database (unless ``db_url`` is given), the proof images
        (``proofs/``) and the server secret (``secret.key``). Created if missing.
    db_url
        A SQLAlchemy URL; ``postgresql://...`` uses psycopg 3. Default: SQLite in ``data_dir``.
    max_upload_bytes
        Largest proof image accepted.
    login_attempts_per_minute
        Failed logins allowed per (user, client address) in a sliding minute; then 429.
    secure_cookies
        Mark the session and CSRF cookies ``Secure`` (set it when served over HTTPS).
    """

    data_dir: Path
    db_url: str | None = None
    max_upload_bytes: int = DEFAULT_MAX_UPLOAD
    login_attempts_per_minute: int = 5
    secure_cookies: bool = False

    def __post_init__(self) -> None:
        object.__setattr__(self, "data_dir", Path(self.data_dir))
        if self.max_upload_bytes <= 0:
            raise ValueError(f"max_upload_bytes must be positive, got {self.max_upload_bytes}")

    @property
    def url(self) -> str:
        """The database URL in use (``postgresql://`` is mapped to the psycopg 3 driver)."""
        url = self.db_url or sqlite_url(self.data_dir)
        if url.startswith("postgresql://") or url.startswith("postgres://"):
            url = "postgresql+psycopg://" + url.split("://", 1)[1]
        return url

    @property
    def proofs_dir(self) -> Path:
        """Folder of the proof images, named by their SHA-256."""
        return self.data_dir / "proofs"
