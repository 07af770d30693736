"""CSRF protection of the forms: a signed double-submit token.

:func:`token` gives the token a page puts in its forms (hidden field ``csrf_token``) and, when
the browser has none yet, has :class:`CSRFCookieMiddleware` set it as the cookie ``sh_csrf``
(HttpOnly, SameSite=Lax). :func:`protect` — a dependency of every state-changing form route —
accepts a request only if the submitted token (form field, or header ``X-CSRF-Token`` for
htmx / fetch) equals the cookie and carries the server's HMAC. Another site can make the
browser send the cookie but can neither read it nor forge a signed value to submit with it,
and SameSite=Lax keeps the cookie off cross-site POSTs to begin with.
"""

from __future__ import annotations

import hashlib
import hmac
import secrets
from typing import Any

from starlette.requests import Request

from .errors import ApiError

__all__ = ["COOKIE", "FIELD", "HEADER", "token", "new_token", "valid", "protect",
           "check_request", "CSRFCookieMiddleware"]

COOKIE = "sh_csrf"
FIELD = "csrf_token"
HEADER = "x-csrf-token"
SAFE_METHODS = frozenset({"GET", "HEAD", "OPTIONS"})


def _sign(secret: bytes, nonce: str) -> str:
    return hmac.new(secret, f"csrf:{nonce}".encode(), hashlib.sha256).hexdigest()[:32]


def new_token(secret: bytes) -> str:
    """A new signed token ``nonce.signature``."""
    nonce = secrets.token_urlsafe(24)
    return f"{nonce}.{_sign(secret, nonce)}"


def valid(secret: bytes, value: str | None) -> bool:
    """Whether ``value`` is a token this server signed."""
    if not value or value.count(".") != 1:
        return False
    nonce, sig = value.split(".")
    return hmac.compare_digest(sig, _sign(secret, nonce))


def token(request: Any) -> str:
    """The CSRF token for the forms of this response (new cookie set if needed)."""
    state = request.scope.setdefault("state", {})
    if "csrf_set" in state:
        return state["csrf_set"]
    secret = request.app.state.secret
    cookie = request.cookies.get(COOKIE)
    if valid(secret, cookie):
        return cookie
    state["csrf_set"] = new_token(secret)
    return state["csrf_set"]


def rotate(request: Any, response: Any) -> str:
    """A fresh token set on ``response`` now (at login, against fixation)."""
    from .deps import cookie_kwargs

    value = new_token(request.app.state.secret)
    request.scope.setdefault("state", {})["csrf_set"] = value
    response.set_cookie(COOKIE, value, **cookie_kwargs(request))
    return value


def check_request(request: Any, submitted: str | None) -> None:
    """Raise 403 ``csrf_failed`` unless ``submitted`` matches the signed cookie."""
    cookie = request.cookies.get(COOKIE)
    if not (submitted and cookie and hmac.compare_digest(submitted, cookie)
            and valid(request.app.state.secret, cookie)):
        raise ApiError(403, "csrf_failed", "missing or wrong CSRF token; reload the page",
                       field=FIELD)


async def protect(request: Request) -> None:
    """FastAPI dependency: refuse an unsafe request without the right CSRF token."""
    if request.method in SAFE_METHODS:
        return
    submitted = request.headers.get(HEADER)
    if submitted is None:
        ctype = request.headers.get("content-type", "")
        if ctype.startswith(("application/x-www-form-urlencoded", "multipart/form-data")):
            form = await request.form()
            value = form.get(FIELD)
            submitted = value if isinstance(value, str) else None
    check_request(request, submitted)


class CSRFCookieMiddleware:
    """Pure ASGI middleware: sets the ``sh_csrf`` cookie that :func:`token` created."""

    def __init__(self, app: Any, secure: bool = False) -> None:
        self.app = app
        self.secure = secure

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http":
            await self.app(scope, receive, send)
            return

        async def _send(message: Any) -> None:
            if message["type"] == "http.response.start":
                value = scope.get("state", {}).get("csrf_set")
                if value:
                    cookie = f"{COOKIE}={value}; HttpOnly; Path=/; SameSite=Lax"
                    if self.secure:
                        cookie += "; Secure"
                    headers = list(message.get("headers", []))
                    if not any(k == b"set-cookie" and v.startswith(f"{COOKIE}=".encode())
                               for k, v in headers):
                        headers.append((b"set-cookie", cookie.encode()))
                    message = {**message, "headers": headers}
            await send(message)

        await self.app(scope, receive, _send)
