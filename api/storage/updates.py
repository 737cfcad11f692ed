"""Updates of one hypothesis or OAC, serialised and idempotent.

Each update runs in one write transaction that (1) locks the row it changes (``SELECT ... FOR
UPDATE`` on PostgreSQL; the whole database by ``BEGIN IMMEDIATE`` on SQLite), (2) looks up the
``Idempotency-Key`` and returns the first answer if the key was seen, (3) applies the change and
stores the answer under the key, and commits before the caller answers. So concurrent updates of
one hypothesis never lose one, and a retried request is counted once. On SQLite the transaction
is shared with the updates that queued behind the previous commit (`group_commit`), each in its
own savepoint: one that fails is rolled back alone, and none is answered before the commit.
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

from pydantic import BaseModel
from sqlalchemy import select
from sqlalchemy.exc import IntegrityError
from sqlalchemy.orm import Session

from .db import Database
from .models import IdempotencyRecord, utcnow


class KeyReused(Exception):
    """An ``Idempotency-Key`` sent again with another request."""

    def __init__(self, route: str) -> None:
        super().__init__(route)
        self.route = route


@dataclass(frozen=True)
class Answer:
    status: int
    body: dict[str, Any]
    replayed: bool = False


def request_digest(route: str, body: Any) -> str:
    """SHA-256 of a route and a canonical JSON body: what makes two requests "the same"."""
    text = json.dumps([route, body], sort_keys=True, separators=(",", ":"), default=str)
    return hashlib.sha256(text.encode()).hexdigest()


def run_update(
    db: Database,
    *,
    route: str,
    key: str | None,
    body: BaseModel,
    lock: Callable[[Session], Any],
    apply: Callable[[Session, Any], Answer],
) -> Answer:
    """Run ``apply(session, locked_row)`` once per idempotency key, committed on return.

    ``lock(session)`` selects (and on PostgreSQL locks) the row to change; it raises the
    caller's not-found error when there is none. ``body`` is the request; its digest (what a
    retry under the same key must match) is computed only when there is a key. On SQLite the
    transaction may be shared with concurrent updates (`Database.write_shared`): all of this
    runs in the update's own savepoint.
    """
    digest = None if key is None else request_digest(route, body.model_dump(mode="json"))

    def work(s: Session) -> Answer:
        row = lock(s)
        if key is not None:
            seen = s.get(IdempotencyRecord, key)
            if seen is not None:
                if seen.route != route or seen.request_sha256 != digest:
                    raise KeyReused(seen.route)
                return Answer(seen.status, seen.response, replayed=True)
        answer = apply(s, row)
        if key is not None:
            s.add(
                IdempotencyRecord(
                    key=key,
                    route=route,
                    request_sha256=digest,
                    status=answer.status,
                    response=answer.body,
                    created_at=utcnow(),
                )
            )
            s.flush()
        return answer

    for attempt in range(2):
        try:
            return db.write_shared(work)
        except IntegrityError:
            # the same key committed by a concurrent request on another row: read its answer
            if attempt == 1 or key is None:
                raise
    raise AssertionError("unreachable")


def select_for_update(db: Database, model: type, ident: int):
    """A ``SELECT`` of one row by id, ``FOR UPDATE`` where the database has row locks."""
    return db.lock(select(model).where(model.id == ident))
