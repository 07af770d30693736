"""Wire the pages into the app: routers, ``/static``, the HTML error pages."""

from __future__ import annotations

from typing import Any

from fastapi.staticfiles import StaticFiles

from . import auth, compose, review, robots
from .render import STATIC_DIR, PageError, error_page

__all__ = ["install"]


def install(app: Any) -> None:
    """Include the page routers, mount the static files, render :class:`PageError` as HTML."""
    for module in (auth, compose, review, robots):
        app.include_router(module.router)
    app.mount("/static", StaticFiles(directory=str(STATIC_DIR)), name="web-static")
    app.add_exception_handler(PageError, error_page)
