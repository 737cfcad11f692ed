"""RFC 9457 problem details (``application/problem+json``) for every error the service sends.

Raise `Problem` in a handler; the exception handlers installed by `install` turn it, FastAPI's
request validation errors, Starlette's 404/405 and any unexpected exception (500, logged, never
shown) into ``{"type", "title", "status", "detail", "instance", ...}``.
"""

from __future__ import annotations

import http
import logging
from typing import Any

from fastapi import FastAPI, Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse
from starlette.exceptions import HTTPException as StarletteHTTPException

MEDIA_TYPE = "application/problem+json"
log = logging.getLogger("afford.api")


class Problem(Exception):
    """An error answer: HTTP ``status``, a short ``title``, a ``detail`` naming what is wrong.

    ``extra`` members (``errors``, ``diagnostics``, ...) are added to the document.
    """

    def __init__(
        self,
        status: int,
        title: str,
        detail: str | None = None,
        *,
        headers: dict[str, str] | None = None,
        **extra: Any,
    ) -> None:
        super().__init__(detail or title)
        self.status = status
        self.title = title
        self.detail = detail
        self.headers = headers or {}
        self.extra = extra


def problem_response(
    request: Request,
    status: int,
    title: str | None = None,
    detail: str | None = None,
    *,
    headers: dict[str, str] | None = None,
    **extra: Any,
) -> JSONResponse:
    """The ``application/problem+json`` response for one problem."""
    body: dict[str, Any] = {
        "type": "about:blank",
        "title": title or _phrase(status),
        "status": status,
    }
    if detail:
        body["detail"] = detail
    body["instance"] = request.url.path
    body.update(extra)
    return JSONResponse(body, status_code=status, headers=headers, media_type=MEDIA_TYPE)


def _phrase(status: int) -> str:
    try:
        return http.HTTPStatus(status).phrase
    except ValueError:
        return "Error"


def _loc(loc: tuple[Any, ...] | list[Any]) -> str:
    parts = [str(p) for p in loc]
    if parts and parts[0] in ("body", "query", "path", "header", "cookie"):
        where, rest = parts[0], parts[1:]
        return f"{where}.{'.'.join(rest)}" if rest else where
    return ".".join(parts)


async def _on_problem(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, Problem)
    return problem_response(
        request, exc.status, exc.title, exc.detail, headers=exc.headers, **exc.extra
    )


async def _on_validation(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, RequestValidationError)
    errors = [
        {"field": _loc(e.get("loc", ())), "message": str(e.get("msg", "")), "type": e.get("type")}
        for e in exc.errors()
    ]
    detail = "; ".join(f"{e['field']}: {e['message']}" for e in errors[:5]) or "invalid request"
    return problem_response(request, 422, "Invalid request", detail, errors=errors)


async def _on_http(request: Request, exc: Exception) -> JSONResponse:
    assert isinstance(exc, StarletteHTTPException)
    detail = exc.detail if isinstance(exc.detail, str) else None
    if exc.status_code == 404 and detail in (None, "Not Found"):
        detail = f"no route {request.method} {request.url.path}"
    elif exc.status_code == 405 and detail in (None, "Method Not Allowed"):
        detail = f"{request.method} is not allowed on {request.url.path}"
    return problem_response(
        request, exc.status_code, None, detail, headers=getattr(exc, "headers", None)
    )


async def _on_error(request: Request, exc: Exception) -> JSONResponse:
    log.error("unhandled error on %s %s", request.method, request.url.path, exc_info=exc)
    return problem_response(
        request, 500, None, "the server failed to answer this request; the error is logged"
    )


def install(app: FastAPI) -> None:
    """Install the problem-details handlers on ``app``."""
    app.add_exception_handler(Problem, _on_problem)
    app.add_exception_handler(RequestValidationError, _on_validation)
    app.add_exception_handler(StarletteHTTPException, _on_http)
    app.add_exception_handler(Exception, _on_error)


def field_error(field: str, message: str) -> Problem:
    """422 for one bad request field (``query.near``, ``form.up``), as validation errors read."""
    return Problem(
        422,
        "Invalid request",
        f"{field}: {message}",
        errors=[{"field": field, "message": message, "type": "value_error"}],
    )


def key_reused(route: str) -> Problem:
    """422 for an ``Idempotency-Key`` first sent with another request."""
    return Problem(
        422,
        "Idempotency-Key reused",
        f"this Idempotency-Key was first sent with another request ({route})",
    )


def not_found(what: str, ident: object) -> Problem:
    """404 for a missing resource, naming it."""
    return Problem(404, f"{what.capitalize()} not found", f"no {what} {ident}")


PROBLEM_RESPONSES: dict[int | str, dict[str, Any]] = {
    status: {
        "description": _phrase(status),
        "content": {MEDIA_TYPE: {"schema": {"$ref": "#/components/schemas/Problem"}}},
    }
    for status in (401, 403, 404, 422)
}
"""``responses=`` for routes: the problem statuses every route may answer."""
