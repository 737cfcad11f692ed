"""Dependencies shared by the routers: the running service's parts, paging parameters."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

from fastapi import Depends, Query, Request
from fastapi import Path as PathParam

from .jobs import JobRunner
from .problems import field_error
from .rules import RuleRegistry
from .settings import Settings
from .storage import Database, repo


@dataclass(frozen=True)
class Service:
    """What one app holds: settings, database, rule sets, worker, folders."""

    settings: Settings
    db: Database
    rules: RuleRegistry
    runner: JobRunner | None
    scenes_dir: Path
    tmp_dir: Path
    schema_revision: str


async def get_service(request: Request) -> Service:
    """The app's `Service` (``async``: no I/O, so no thread-pool hop per request)."""
    return request.app.state.service


ServiceDep = Annotated[Service, Depends(get_service)]


#: Items per page by default and at most (``?limit=``), and the longest ``?cursor=`` accepted.
PAGE_LIMIT_DEFAULT, PAGE_LIMIT_MAX, CURSOR_MAX_CHARS = 100, 1000, 200


@dataclass(frozen=True)
class Page:
    after: int | None
    limit: int


async def page(
    cursor: Annotated[
        str | None,
        Query(max_length=CURSOR_MAX_CHARS, description="the 'next' of the previous page"),
    ] = None,
    limit: Annotated[
        int, Query(ge=1, le=PAGE_LIMIT_MAX, description="items per page")
    ] = PAGE_LIMIT_DEFAULT,
) -> Page:
    try:
        after = repo.decode_cursor(cursor)
    except ValueError as exc:
        raise field_error("query.cursor", str(exc)) from None
    return Page(after, limit)


PageDep = Annotated[Page, Depends(page)]

MAX_ID = 2**31 - 1  # PostgreSQL INTEGER
Id = Annotated[int, PathParam(ge=1, le=MAX_ID)]
