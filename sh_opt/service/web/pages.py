"""Wire the pages into the app: routers, ``/static``, the HTML error pages, security headers."""

from __future__ import annotations

from typing import Any

from fastapi.staticfiles import StaticFiles

from . import auth, compose, review, robots
from .render import STATIC_DIR, PageError, error_page

__all__ = ["install", "PAGE_HEADERS", "PageHeadersMiddleware"]

PAGE_HEADERS = {
    # everything a page uses comes from this server: no inline script or style, no framing
    # (a framed page could trick a verifier into clicking Approve), forms post only here
    "content-security-policy": (
        "default-src 'self'; script-src 'self'; style-src 'self'; img-src 'self'; "
        "frame-ancestors 'none'; form-action 'self'; base-uri 'none'; object-src 'none'"
    ),
    "x-frame-options": "DENY",
    "x-content-type-options": "nosniff",
    "referrer-policy": "same-origin",
}
"""Headers added to every page response (not to ``/api``, ``/docs``, ``/openapi.json``)."""

_NOT_PAGES = ("/api", "/docs", "/openapi.json", "/health")


class PageHeadersMiddleware:
    """Pure ASGI middleware adding :data:`PAGE_HEADERS` to the pages' responses."""

    def __init__(self, app: Any) -> None:
        self.app = app
        self._headers = [(k.encode(), v.encode()) for k, v in PAGE_HEADERS.items()]

    async def __call__(self, scope: Any, receive: Any, send: Any) -> None:
        if scope["type"] != "http" or scope.get("path", "").startswith(_NOT_PAGES):
            await self.app(scope, receive, send)
            return

        async def _send(message: Any) -> None:
            if message["type"] == "http.response.start":
                have = {k.lower() for k, _ in message.get("headers", [])}
                extra = [(k, v) for k, v in self._headers if k not in have]
                message = {**message, "headers": [*message.get("headers", []), *extra]}
            await send(message)

        await self.app(scope, receive, _send)


def install(app: Any) -> None:
    """Include the page routers, mount the static files, render :class:`PageError` as HTML,
    add the pages' security headers."""
    for module in (auth, compose, review, robots):
        app.include_router(module.router)
    app.mount("/static", StaticFiles(directory=str(STATIC_DIR)), name="web-static")
    app.add_exception_handler(PageError, error_page)
    app.add_middleware(PageHeadersMiddleware)
