"""Users, robots and their API tokens (the service functions behind ``sh-opt token/user``)."""

from __future__ import annotations

from sqlalchemy import select
from sqlalchemy.orm import Session

from .errors import ApiError
from .models import ROLES, ApiToken, User, utcnow
from .security import hash_password, new_token, token_hash

__all__ = [
    "get_or_create_user", "add_user", "add_token", "revoke_token", "list_tokens",
    "user_by_token", "user_by_name",
]

NAME_MAX = 200
PREFIX_LEN = 12  # 'sho_' and 8 random characters: shown in listings, enough to revoke


def _check_role(role: str) -> None:
    if role not in ROLES:
        raise ApiError(422, "unknown_role", f"unknown role {role!r}; expected one of "
                       f"{', '.join(ROLES)}", field="role")


def _check_name(name: str) -> None:
    if not name or len(name) > NAME_MAX or name != name.strip():
        raise ApiError(422, "invalid_name",
                       f"a name must be 1 to {NAME_MAX} characters without surrounding spaces, "
                       f"got {name!r}", field="name")


def user_by_name(s: Session, name: str) -> User | None:
    """The user or robot called ``name``, if any."""
    return s.scalars(select(User).where(User.name == name)).first()


def get_or_create_user(s: Session, name: str, role: str) -> User:
    """The user ``name`` (created with ``role`` if missing; refused if it has another role)."""
    _check_role(role)
    _check_name(name)
    user = user_by_name(s, name)
    if user is None:
        user = User(name=name, role=role)
        s.add(user)
        s.flush()
    elif user.role != role:
        raise ApiError(409, "role_mismatch",
                       f"user {name!r} exists with role {user.role!r}, not {role!r}",
                       field="role")
    return user


def add_user(s: Session, name: str, role: str, password: str | None = None) -> User:
    """Create (or update the password of) a user; the password is stored as argon2id."""
    user = get_or_create_user(s, name, role)
    if password is not None:
        if role == "robot":
            raise ApiError(422, "robot_password", "robots log in with tokens, not passwords",
                           field="password")
        user.password_hash = hash_password(password)
    return user


def add_token(s: Session, name: str, role: str) -> tuple[User, str]:
    """Create the user if needed and a new API token for it; returns ``(user, token)``.

    The token is returned once and stored only as its SHA-256.
    """
    user = get_or_create_user(s, name, role)
    token = new_token()
    s.add(ApiToken(user_id=user.id, token_sha256=token_hash(token), prefix=token[:PREFIX_LEN]))
    s.flush()
    return user, token


def revoke_token(s: Session, prefix: str) -> int:
    """Revoke the live token shown by :func:`list_tokens` as ``prefix`` (or given whole).

    Returns how many tokens were revoked (0 or 1: prefixes carry 48 random bits).
    """
    if len(prefix) < PREFIX_LEN:
        raise ApiError(422, "prefix_too_short",
                       f"give the {PREFIX_LEN}-character prefix that 'token list' shows",
                       field="prefix")
    live = select(ApiToken).where(ApiToken.revoked_at.is_(None))
    if len(prefix) == PREFIX_LEN:
        hit = s.scalars(live.where(ApiToken.prefix == prefix)).all()
    else:
        hit = s.scalars(live.where(ApiToken.token_sha256 == token_hash(prefix))).all()
    for t in hit:
        t.revoked_at = utcnow()
    return len(hit)


def list_tokens(s: Session) -> list[tuple[ApiToken, User]]:
    """Every token with its user (only the prefix of a token is known)."""
    rows = s.execute(select(ApiToken, User).join(User).order_by(ApiToken.id))
    return [(t, u) for t, u in rows]


def user_by_token(s: Session, token: str) -> User | None:
    """The user a live (not revoked) token belongs to, or ``None``."""
    row = s.execute(
        select(User).join(ApiToken, ApiToken.user_id == User.id)
        .where(ApiToken.token_sha256 == token_hash(token), ApiToken.revoked_at.is_(None))
    ).scalars().first()
    return row
