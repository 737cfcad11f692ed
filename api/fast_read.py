"""The hot read, ``GET /v1/scenes/{id}/hypotheses``, answered below FastAPI when it plainly can be.

A robot polls this route; FastAPI's dependency solving and query validation cost it more server
CPU than the database (bench/serve.py; docs/performance.md, 2026-12-17 session 6). This ASGI
middleware answers the requests whose every part it can check in a few string tests — a
well-formed path id, the bearer token (or ``--public-read``), only the parameters ``cursor``,
``limit``, ``affordance``, ``min_confidence``, ``state``, ``shape``, each once, with a value in
the strict form below, and a non-empty page — with the same query and the same bytes as the
route. Everything else (``class``, ``near``/``radius``, a missing or wrong token, a value in any
other spelling, an unknown scene, an empty page) falls through to the FastAPI route, which stays
the documented contract (OpenAPI, RFC 9457 problems naming the field): the fast path only takes
requests the route would answer 200, and answers them as the route does.

On SQLite the page is read on the event loop (a read of 100 rows in WAL mode does not wait on
writers and costs less than the hop to a worker thread); on PostgreSQL, whose reads wait on the
network, in the thread pool.
"""

from __future__ import annotations

import re
from typing import Any, get_args
from urllib.parse import parse_qsl

from anyio import to_thread

from .auth import refusal
from .deps import CURSOR_MAX_CHARS, MAX_ID, PAGE_LIMIT_DEFAULT, PAGE_LIMIT_MAX
from .routers.hypotheses import NAME_MAX_CHARS
from .schemas import HypothesisState, Shape
from .storage import repo

_PATH = re.compile(r"/v1/scenes/([1-9][0-9]{0,9})/hypotheses")
_LIMIT = re.compile(r"[1-9][0-9]{0,3}")
_CONFIDENCE = re.compile(r"[01](?:\.[0-9]{1,17})?")
_STATES = frozenset(get_args(HypothesisState))
_SHAPES = frozenset(get_args(Shape))
_HEADERS = [(b"content-type", b"application/json")]
INLINE = frozenset({"sqlite"})  # the databases read on the event loop (the others: thread pool)


def _query(raw: bytes) -> dict[str, Any] | None:
    """The page's arguments from the query string, or None for anything not plainly valid."""
    out: dict[str, Any] = {"after": None, "limit": PAGE_LIMIT_DEFAULT}
    if not raw:
        return out
    try:
        pairs = parse_qsl(raw.decode("latin-1"), keep_blank_values=True)
    except ValueError:
        return None
    seen: set[str] = set()
    for name, value in pairs:
        if name in seen or not value:
            return None
        seen.add(name)
        if name == "limit":
            if not _LIMIT.fullmatch(value) or int(value) > PAGE_LIMIT_MAX:
                return None
            out["limit"] = int(value)
        elif name == "cursor":
            if len(value) > CURSOR_MAX_CHARS:
                return None
            try:
                out["after"] = repo.decode_cursor(value)
            except ValueError:
                return None
        elif name == "affordance":
            if len(value) > NAME_MAX_CHARS:
                return None
            out["affordance"] = value
        elif name == "min_confidence":
            if not _CONFIDENCE.fullmatch(value) or float(value) > 1.0:
                return None
            out["min_confidence"] = float(value)
        elif name == "state" and value in _STATES:
            out["state"] = value
        elif name == "shape" and value in _SHAPES:
            out["shape"] = value
        else:  # class, near, radius, anything unknown or misspelt: the route's
            return None
    return out


def _authorised(scope: dict[str, Any]) -> bool:
    """Whether `afford.api.auth` lets this read through (its first Authorization header, as
    Starlette's ``request.headers.get`` reads it); a refusal is the route's to answer."""
    header = next((v for k, v in scope["headers"] if k == b"authorization"), b"")
    return refusal(scope["app"].state.settings, header.decode("latin-1"), write=False) is None


def _page(service: Any, scene_id: int, args: dict[str, Any]) -> bytes | None:
    after, limit = args.pop("after"), args.pop("limit")
    filt = repo.HypothesisFilter(**args)
    with service.db.read_rows() as c:
        items, nxt = repo.list_hypotheses(c, scene_id, filt, after=after, limit=limit)
    if not items:  # an unknown scene (404) or an empty page: the route decides
        return None
    return repo.page_body(items, nxt)


class FastRead:
    """ASGI middleware: the plainly valid lists of hypotheses, answered without the framework."""

    def __init__(self, app: Any) -> None:
        self.app = app

    async def __call__(self, scope: dict[str, Any], receive: Any, send: Any) -> None:
        if scope["type"] == "http" and scope["method"] == "GET":
            m = _PATH.fullmatch(scope["path"])
            if m is not None and int(m[1]) <= MAX_ID:
                body = await self._answer(scope, int(m[1]))
                if body is not None:
                    headers = [(b"content-length", str(len(body)).encode()), *_HEADERS]
                    await send({"type": "http.response.start", "status": 200, "headers": headers})
                    await send({"type": "http.response.body", "body": body})
                    return
        await self.app(scope, receive, send)

    async def _answer(self, scope: dict[str, Any], scene_id: int) -> bytes | None:
        service = getattr(scope["app"].state, "service", None)
        if service is None or not _authorised(scope):
            return None
        args = _query(scope["query_string"])
        if args is None:
            return None
        if service.db.dialect in INLINE:
            return _page(service, scene_id, args)
        return await to_thread.run_sync(_page, service, scene_id, args)
