"""Who may see a page: FastAPI dependencies as ``Annotated`` aliases.

Pages take only the session cookie (robots have no password and use the REST API). Without a
login a page redirects to ``/login?next=...`` (the backend's handler of ``LoginRequired``); a
logged-in user without the role gets a 403 HTML page.
"""

from __future__ import annotations

from typing import Annotated

from fastapi import Depends
from sqlalchemy.orm import Session

from .. import csrf, deps
from ..errors import LoginRequired
from ..models import User
from .render import require_role

__all__ = [
    "READERS", "DB", "MaybeUser", "Reader", "Admin", "reader", "admin", "CSRF",
]

READERS = ("admin", "verifier")
"""Roles that may read every page and judge proofs."""

DB = Annotated[Session, Depends(deps.get_session)]
MaybeUser = Annotated[User | None, Depends(deps.page_user)]


def reader(user: MaybeUser) -> User:
    """The logged-in admin or verifier (login redirect otherwise, 403 for another role)."""
    if user is None:
        raise LoginRequired()
    return require_role(user, READERS)


def admin(user: MaybeUser) -> User:
    """The logged-in admin (login redirect otherwise, 403 for another role)."""
    if user is None:
        raise LoginRequired()
    return require_role(user, ("admin",))


Reader = Annotated[User, Depends(reader)]
Admin = Annotated[User, Depends(admin)]

CSRF = [Depends(csrf.protect)]
"""``dependencies=CSRF`` on every state-changing page route (the backend's signed
double-submit check, :func:`sh_opt.service.csrf.protect`)."""
