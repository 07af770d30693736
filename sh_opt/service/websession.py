"""Browser log-in: argon2 passwords, a rate limit, server-side sessions in a cookie.

The cookie ``sh_session`` (HttpOnly, SameSite=Lax, Secure over HTTPS) holds 32 random bytes;
the table ``web_sessions`` holds their SHA-256 and the expiry (:data:`SESSION_TTL`), so a
stolen database yields no usable session and logging out ends the session on the server.
"""

from __future__ import annotations

import datetime as dt
import hashlib
import secrets
from typing import Any

from sqlalchemy import delete, select
from sqlalchemy.orm import Session

from .errors import ApiError
from .models import User, WebSession, utcnow
from .security import verify_password

__all__ = ["COOKIE", "SESSION_TTL", "login", "start", "end", "user_from_cookie"]

COOKIE = "sh_session"
SESSION_TTL = dt.timedelta(hours=12)
_DUMMY_HASH: list[str] = []


def _sha(value: str) -> str:
    return hashlib.sha256(value.encode()).hexdigest()


def _client(request: Any) -> str:
    return request.client.host if request.client else "?"


def login(s: Session, request: Any, name: str, password: str) -> User:
    """Check a user's password, at most N failures per (user, client address) a minute.

    Raises
    ------
    ApiError
        429 ``rate_limited`` (with ``Retry-After``) after too many failures — also for the
        right password, until the window passes; 401 ``bad_credentials`` for an unknown user,
        a robot or a wrong password (one message for all, so names cannot be probed).
    """
    limiter = request.app.state.login_limiter
    key = (name, _client(request))
    wait = limiter.blocked(key)
    if wait:
        raise ApiError(429, "rate_limited", "too many failed log-ins; try again later",
                       headers={"Retry-After": str(int(wait) + 1)})
    user = s.scalars(select(User).where(User.name == name)).first()
    if user is None or user.role == "robot" or not user.password_hash:
        if not _DUMMY_HASH:  # same work as a real check, so timing does not tell names
            from .security import hash_password

            _DUMMY_HASH.append(hash_password(secrets.token_hex(8)))
        verify_password(_DUMMY_HASH[0], password)
        ok = False
    else:
        ok = verify_password(user.password_hash, password)
    if not ok:
        limiter.hit(key)
        raise ApiError(401, "bad_credentials", "unknown user or wrong password")
    limiter.reset(key)
    return user


def start(s: Session, request: Any, response: Any, user: User) -> None:
    """Open a session for ``user``: a DB row and the cookie on ``response``; new CSRF token."""
    from . import csrf
    from .deps import cookie_kwargs

    value = secrets.token_urlsafe(32)
    s.add(WebSession(user_id=user.id, session_sha256=_sha(value),
                     expires_at=utcnow() + SESSION_TTL))
    s.flush()
    response.set_cookie(COOKIE, value, max_age=int(SESSION_TTL.total_seconds()),
                        **cookie_kwargs(request))
    csrf.rotate(request, response)


def end(s: Session, request: Any, response: Any) -> None:
    """Log out: delete the session row and the cookie."""
    from .deps import cookie_kwargs

    value = request.cookies.get(COOKIE)
    if value:
        s.execute(delete(WebSession).where(WebSession.session_sha256 == _sha(value)))
    response.delete_cookie(COOKIE, **cookie_kwargs(request))


def user_from_cookie(s: Session, request: Any) -> User | None:
    """The user of a live session cookie, or ``None``."""
    value = request.cookies.get(COOKIE)
    if not value:
        return None
    row = s.scalars(select(WebSession).where(WebSession.session_sha256 == _sha(value))).first()
    if row is None:
        return None
    expires = row.expires_at if row.expires_at.tzinfo else row.expires_at.replace(tzinfo=dt.UTC)
    if expires < utcnow():
        return None
    return row.user
