"""The tables of the service (SQLAlchemy 2 declarative models).

The schema is created and upgraded by the Alembic migrations in ``migrations/``; a test checks
that the migrated database and these models agree. Times are UTC. Instances are stored as the
JSON text of the sh_opt instance format, so an environment round-trips through
:class:`sh_opt.Instance` unchanged.
"""

from __future__ import annotations

import datetime as dt

from sqlalchemy import (
    JSON,
    DateTime,
    Float,
    ForeignKey,
    Integer,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column, relationship

__all__ = [
    "Base", "User", "ApiToken", "WebSession", "Environment", "Task", "Hunt", "Proof", "Verdict",
    "ROLES", "HUNT_STATES", "PROOF_STATES", "utcnow",
]

ROLES = ("admin", "verifier", "robot")
HUNT_STATES = ("assigned", "running", "done", "aborted")
PROOF_STATES = ("unverified", "verified", "rejected")


def utcnow() -> dt.datetime:
    """The current time in UTC (timezone-aware)."""
    return dt.datetime.now(dt.UTC)


class Base(DeclarativeBase):
    """Declarative base of every table."""


class User(Base):
    """A person (admin, verifier) or a robot; robots are users of role ``robot``."""

    __tablename__ = "users"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200), unique=True)
    role: Mapped[str] = mapped_column(String(20))
    password_hash: Mapped[str | None] = mapped_column(String(200), nullable=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class ApiToken(Base):
    """An API token: only its SHA-256 is stored (see :mod:`sh_opt.service.security`)."""

    __tablename__ = "api_tokens"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    token_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    prefix: Mapped[str] = mapped_column(String(16))
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    revoked_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    user: Mapped[User] = relationship()


class WebSession(Base):
    """A logged-in browser: the cookie holds a random value, the table its SHA-256."""

    __tablename__ = "web_sessions"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id", ondelete="CASCADE"), index=True)
    session_sha256: Mapped[str] = mapped_column(String(64), unique=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    expires_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True))
    user: Mapped[User] = relationship()


class Environment(Base):
    """An sh_opt instance (map, start, objects with typed-in priors) and its prior strength."""

    __tablename__ = "environments"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    name: Mapped[str] = mapped_column(String(200))
    instance_json: Mapped[str] = mapped_column(Text)
    strength: Mapped[float] = mapped_column(Float, default=2.0)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Task(Base):
    """"Find object X and take a picture" in one environment."""

    __tablename__ = "tasks"
    __table_args__ = (UniqueConstraint("environment_id", "object", name="uq_task_object"),)
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    environment_id: Mapped[int] = mapped_column(ForeignKey("environments.id"), index=True)
    object: Mapped[str] = mapped_column(String(200))
    description: Mapped[str] = mapped_column(Text)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Hunt(Base):
    """Tasks of one environment assigned to one robot; ``assigned -> running -> done|aborted``."""

    __tablename__ = "hunts"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    environment_id: Mapped[int] = mapped_column(ForeignKey("environments.id"), index=True)
    robot_id: Mapped[int] = mapped_column(ForeignKey("users.id"), index=True)
    objects: Mapped[list[str]] = mapped_column(JSON)
    state: Mapped[str] = mapped_column(String(20), default="assigned")
    instance_json: Mapped[str] = mapped_column(Text)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    started_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    finished_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    travelled: Mapped[float | None] = mapped_column(Float, nullable=True)
    path: Mapped[list[str] | None] = mapped_column(JSON, nullable=True)
    robot: Mapped[User] = relationship()
    environment: Mapped[Environment] = relationship()


class Proof(Base):
    """A picture as proof that ``object`` was found at ``node``; judged by a verifier."""

    __tablename__ = "proofs"
    __table_args__ = (
        UniqueConstraint("robot_id", "idempotency_key", name="uq_proof_idempotency"),
    )
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    hunt_id: Mapped[int] = mapped_column(ForeignKey("hunts.id"), index=True)
    robot_id: Mapped[int] = mapped_column(ForeignKey("users.id"))
    object: Mapped[str] = mapped_column(String(200))
    node: Mapped[str] = mapped_column(String(200))
    image_sha256: Mapped[str] = mapped_column(String(64))
    image_type: Mapped[str] = mapped_column(String(10))
    image_size: Mapped[int] = mapped_column(Integer)
    state: Mapped[str] = mapped_column(String(20), default="unverified", index=True)
    idempotency_key: Mapped[str | None] = mapped_column(String(200), nullable=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    hunt: Mapped[Hunt] = relationship()


class Verdict(Base):
    """Audit log: who moved which proof from which state to which, and when."""

    __tablename__ = "verdicts"
    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    proof_id: Mapped[int] = mapped_column(ForeignKey("proofs.id"), index=True)
    user_id: Mapped[int] = mapped_column(ForeignKey("users.id"))
    from_state: Mapped[str] = mapped_column(String(20))
    to_state: Mapped[str] = mapped_column(String(20))
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    user: Mapped[User] = relationship()
