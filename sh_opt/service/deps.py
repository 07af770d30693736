"""FastAPI dependencies: the DB session of a request and who is asking.

``/api`` accepts ``Authorization: Bearer TOKEN`` or a browser session cookie (then an unsafe
method also needs the CSRF header, see :mod:`sh_opt.service.csrf`); pages accept only the
cookie (:func:`page_user`, :func:`require_page_user`).
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from typing import Any

from fastapi import Depends, Request
from sqlalchemy.engine import Connection
from sqlalchemy.orm import Session

from . import csrf, websession
from .accounts import user_by_token
from .errors import ApiError, LoginRequired
from .fastpath import Caller, caller_by_token
from .models import User

__all__ = ["get_session", "api_user", "require_role", "page_user", "require_page_user",
           "user_from_request", "request_caller", "bearer_token", "cookie_kwargs"]

SAFE_METHODS = csrf.SAFE_METHODS


def cookie_kwargs(request: Any) -> dict[str, Any]:
    """Attributes of every cookie the service sets (HttpOnly, SameSite=Lax, Path=/)."""
    secure = bool(request.app.state.settings.secure_cookies)
    return {"httponly": True, "samesite": "lax", "secure": secure, "path": "/"}


def get_session(request: Request) -> Iterator[Session]:
    """A DB session for this request: a write transaction unless the method is safe.

    It commits after the endpoint returns; endpoints that acknowledge a write commit
    themselves first (``session.commit()``), so nothing is acknowledged before it is durable.
    """
    with request.app.state.db.session(write=request.method not in SAFE_METHODS) as s:
        yield s


def user_from_request(s: Session, request: Request) -> User:
    """Authenticate ``/api``: bearer token, else session cookie (+ CSRF header if unsafe).

    Raises
    ------
    ApiError
        401 ``missing_token`` / ``bad_token``; 403 ``csrf_failed``.
    """
    token = bearer_token(request)
    if token is not None:
        user = user_by_token(s, token)
        if user is None:
            raise _unknown_token()
        return user
    return _cookie_user(s, request)


_CHALLENGE = {"WWW-Authenticate": "Bearer"}


def _unknown_token() -> ApiError:
    return ApiError(401, "bad_token", "unknown or revoked token", headers=_CHALLENGE)


def bearer_token(request: Request) -> str | None:
    """The token of ``Authorization: Bearer TOKEN`` (``None`` without the header; 401 if bad)."""
    auth = request.headers.get("authorization")
    if auth is None:
        return None
    scheme, _, token = auth.partition(" ")
    token = token.strip()
    if scheme.lower() != "bearer" or not token:
        raise ApiError(401, "bad_token", "the Authorization header must be 'Bearer TOKEN'",
                       headers=_CHALLENGE)
    return token


def _cookie_user(s: Session, request: Request) -> User:
    user = websession.user_from_cookie(s, request)
    if user is None:
        raise ApiError(401, "missing_token", "this needs 'Authorization: Bearer TOKEN'",
                       headers=_CHALLENGE)
    if request.method not in SAFE_METHODS:
        csrf.check_request(request, request.headers.get(csrf.HEADER))
    return user


def request_caller(conn: Connection, request: Request) -> Caller:
    """:func:`user_from_request` on a Core connection, as a :class:`~.fastpath.Caller`.

    A bearer token is looked up by its digest in one statement; a session cookie (people in
    a browser) goes through the ORM as everywhere else.
    """
    token = bearer_token(request)
    if token is not None:
        caller = caller_by_token(conn, token)
        if caller is None:
            raise _unknown_token()
        return caller
    with Session(bind=conn) as s:
        user = _cookie_user(s, request)
        return Caller(user.id, user.name, user.role)


def api_user(request: Request, s: Session = Depends(get_session)) -> User:
    """Dependency: the authenticated user of an ``/api`` request (401 otherwise)."""
    return user_from_request(s, request)


def require_role(*roles: str) -> Callable[..., User]:
    """Dependency factory: the ``/api`` user, 403 ``wrong_role`` unless it has one of ``roles``."""

    def _dep(user: User = Depends(api_user)) -> User:
        if user.role not in roles:
            raise ApiError(403, "wrong_role",
                           f"this needs role {' or '.join(roles)}; {user.name!r} is {user.role}")
        return user

    return _dep


def page_user(request: Request, s: Session = Depends(get_session)) -> User | None:
    """Dependency: the user logged in by the session cookie, or ``None``."""
    return websession.user_from_cookie(s, request)


def require_page_user(*roles: str) -> Callable[..., User]:
    """Dependency factory for pages: login required (redirect), then one of ``roles`` (403)."""

    def _dep(user: User | None = Depends(page_user)) -> User:
        if user is None:
            raise LoginRequired()
        if roles and user.role not in roles:
            raise ApiError(403, "wrong_role",
                           f"this page needs role {' or '.join(roles)}; you are {user.role}")
        return user

    return _dep
