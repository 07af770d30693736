"""Log in, log out, and the overview page."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Form, Request
from fastapi.responses import HTMLResponse, RedirectResponse, Response

from .. import websession
from ..errors import ApiError
from .access import CSRF, DB, MaybeUser, Reader
from .render import render, safe_next

router = APIRouter(include_in_schema=False)


@router.get("/login", response_class=HTMLResponse)
def login_form(request: Request, user: MaybeUser, next: str = "/") -> Response:
    """The login form (a logged-in user goes straight on)."""
    if user is not None:
        return RedirectResponse(safe_next(next), status_code=303)
    return render(request, "login.html", None, next=safe_next(next), name="")


@router.post("/login", dependencies=CSRF)
def login(
    request: Request,
    s: DB,
    name: Annotated[str, Form()] = "",
    password: Annotated[str, Form()] = "",
    next: Annotated[str, Form()] = "/",
) -> Response:
    """Check the password (rate-limited by the backend) and start a session."""
    try:
        user = websession.login(s, request, name, password)
    except ApiError as exc:
        if exc.status not in (401, 429):
            raise
        message = (
            "Too many failed attempts: wait a minute and try again."
            if exc.status == 429
            else "Wrong name or password."
        )
        return render(
            request, "login.html", None, status=exc.status, next=safe_next(next), name=name,
            flash=message, flash_kind="error",
        )
    response = RedirectResponse(safe_next(next), status_code=303)
    websession.start(s, request, response, user)
    s.commit()  # the session row is durable before the browser follows the redirect
    return response


@router.post("/logout", dependencies=CSRF)
def logout(request: Request, s: DB) -> Response:
    """End the session and go back to the login form."""
    response = RedirectResponse("/login?flash=logout", status_code=303)
    websession.end(s, request, response)
    s.commit()
    return response


@router.get("/", response_class=HTMLResponse)
def overview(request: Request, user: Reader, s: DB) -> Response:
    """Pending proofs, recent hunts and the environments."""
    from .. import services

    pending = services.pending_proofs(s)
    hunts = services.list_hunts(s)
    envs = services.list_environments(s)
    return render(
        request, "overview.html", user, s, pending=pending[:10], n_pending=len(pending),
        hunts=sorted(hunts, key=lambda h: h.id, reverse=True)[:10], environments=envs,
    )
