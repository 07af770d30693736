"""The one error shape of the service: ``{"error": {"code", "message", "field"}}``.

Every refusal — a bad token, a wrong role, an unknown id, an oversized or non-image upload, an
invalid body — is an :class:`ApiError` (or is turned into one by the handlers installed with
:func:`install_handlers`), so clients parse one structure whatever went wrong.
"""

from __future__ import annotations

from typing import Any

__all__ = ["ApiError", "LoginRequired", "error_body", "install_handlers"]


class ApiError(Exception):
    """A refusal with its HTTP status, a stable machine code, a message and the field at fault.

    Parameters
    ----------
    status
        HTTP status (401, 403, 404, 409, 413, 415, 422, 429 ...).
    code
        Stable identifier, e.g. ``"unknown_object"``, ``"not_your_hunt"``.
    message
        For people: what is wrong, with the offending value.
    field
        The request field at fault (``"object"``, ``"node"``, ``"image"``), if any.
    """

    def __init__(self, status: int, code: str, message: str, field: str | None = None,
                 headers: dict[str, str] | None = None) -> None:
        super().__init__(message)
        self.status = status
        self.code = code
        self.message = message
        self.field = field
        self.headers = headers


class LoginRequired(Exception):
    """A page needs a logged-in user: pages answer with a redirect to ``/login``."""


def error_body(code: str, message: str, field: str | None = None) -> dict[str, Any]:
    """The JSON body of every error response."""
    return {"error": {"code": code, "message": message, "field": field}}


def _field_of(loc: Any) -> str | None:
    parts = [str(p) for p in (loc or ()) if p not in ("body", "query", "path", "header")]
    return ".".join(parts) or None


def install_handlers(app: Any) -> None:
    """Map every error of the app to :func:`error_body` (FastAPI's own included)."""
    from fastapi.exceptions import RequestValidationError
    from fastapi.responses import JSONResponse, RedirectResponse
    from starlette.exceptions import HTTPException as StarletteHTTPException

    @app.exception_handler(ApiError)
    async def _api_error(request: Any, exc: ApiError) -> JSONResponse:
        return JSONResponse(error_body(exc.code, exc.message, exc.field), status_code=exc.status,
                            headers=exc.headers)

    @app.exception_handler(RequestValidationError)
    async def _invalid(request: Any, exc: RequestValidationError) -> JSONResponse:
        errs = exc.errors()
        first = errs[0] if errs else {}
        field = _field_of(first.get("loc"))
        msg = first.get("msg", "invalid request")
        message = f"{field}: {msg}" if field else msg
        return JSONResponse(error_body("invalid_body", message, field), status_code=422)

    @app.exception_handler(StarletteHTTPException)
    async def _http(request: Any, exc: StarletteHTTPException) -> JSONResponse:
        code = {404: "not_found", 405: "method_not_allowed", 401: "unauthorized",
                403: "forbidden"}.get(exc.status_code, "http_error")
        detail = exc.detail if isinstance(exc.detail, str) else str(exc.detail)
        return JSONResponse(error_body(code, detail), status_code=exc.status_code,
                            headers=getattr(exc, "headers", None))

    @app.exception_handler(LoginRequired)
    async def _login(request: Any, exc: LoginRequired) -> RedirectResponse:
        from urllib.parse import quote

        target = request.url.path + (f"?{request.url.query}" if request.url.query else "")
        return RedirectResponse(f"/login?next={quote(target, safe='')}", status_code=303)
