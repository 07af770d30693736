"""Templates, the context every page gets, the role check and the HTML error pages."""

from __future__ import annotations

from collections.abc import Callable, Iterable
from pathlib import Path
from typing import Any

from fastapi import Request
from fastapi.responses import HTMLResponse
from fastapi.templating import Jinja2Templates

__all__ = [
    "PageError", "as_page", "TEMPLATES", "STATIC_DIR", "render", "require_role", "FLASHES",
    "safe_next",
]

_HERE = Path(__file__).resolve().parent
STATIC_DIR = _HERE / "static"
TEMPLATES = Jinja2Templates(directory=str(_HERE / "templates"))
TEMPLATES.env.autoescape = True  # every value is escaped, whatever the template's extension

FLASHES = {
    "verified": ("Proof approved: the knowledge base counts the find.", "ok"),
    "rejected": ("Proof rejected: it counts nothing.", "ok"),
    "hunt": ("Hunt created and assigned.", "ok"),
    "task": ("Task added.", "ok"),
    "strength": ("Prior strength set: every exported prior uses it from now on.", "ok"),
    "environment": ("Environment added.", "ok"),
    "logout": ("Logged out.", "ok"),
}
"""Messages a redirect may ask for with ``?flash=KEY`` (fixed texts: nothing from the URL is
shown)."""


class PageError(Exception):
    """A refusal shown as an HTML page (403 wrong role, 404 unknown id, 422 bad form)."""

    def __init__(self, status: int, message: str) -> None:
        super().__init__(message)
        self.status = status
        self.message = message


def as_page(fn: Callable[..., Any], *args: Any) -> Any:
    """Call a backend getter; its 404 ``ApiError`` becomes a 404 page."""
    from ..errors import ApiError

    try:
        return fn(*args)
    except ApiError as exc:
        if exc.status == 404:
            raise PageError(404, exc.message) from exc
        raise


def require_role(user: Any, roles: Iterable[str]) -> Any:
    """Return ``user`` if its role is one of ``roles``, else raise a 403 :class:`PageError`."""
    roles = tuple(roles)
    if user.role not in roles:
        raise PageError(
            403, f"this page is for {' or '.join(roles)}; you are logged in as {user.role}"
        )
    return user


def safe_next(target: str | None, default: str = "/") -> str:
    """A local path to go to after login, never another site (no scheme, no ``//``)."""
    if (
        not target
        or not target.startswith("/")
        or target.startswith("//")
        or "\\" in target
        or any(ord(c) < 32 for c in target)
    ):
        return default
    return target


def _pending_count(s: Any, user: Any) -> int:
    if s is None or user is None or user.role not in ("admin", "verifier"):
        return 0
    from sqlalchemy import func, select

    from ..models import Proof

    return int(s.scalar(select(func.count(Proof.id)).where(Proof.state == "unverified")) or 0)


def render(
    request: Request, template: str, user: Any, s: Any = None, status: int = 200,
    **context: Any,
) -> HTMLResponse:
    """Render ``template`` with ``user``, the CSRF token, the pending count and a flash.

    ``s`` is the request's DB session (the badge of pending proofs is counted in it; a second
    session would wait on the request's own write lock under SQLite).
    """
    from .. import csrf

    flash_key = request.query_params.get("flash")
    flash, kind = FLASHES.get(flash_key or "", (None, None))
    ctx = {
        "user": user,
        "csrf": csrf.token(request),
        "pending_count": _pending_count(s, user),
        "flash": context.pop("flash", flash),
        "flash_kind": context.pop("flash_kind", kind),
        **context,
    }
    return TEMPLATES.TemplateResponse(request, template, ctx, status_code=status)


def error_page(request: Request, exc: PageError) -> HTMLResponse:
    """The HTML page of a :class:`PageError`."""
    return TEMPLATES.TemplateResponse(
        request,
        "error.html",
        {"user": None, "csrf": "", "pending_count": 0, "status": exc.status,
         "message": exc.message, "flash": None},
        status_code=exc.status,
    )
