"""Fixtures of the service tests: every test that takes ``db_url`` runs on SQLite and PostgreSQL.

PostgreSQL comes from ``AFFORD_TEST_POSTGRES_URL`` (.ci/run starts one with scripts/services.sh)
or, without it, from a throwaway cluster started here; tests skip when none can start, except
under ``CI=true``, where they fail.
"""

from __future__ import annotations

import os
import uuid
from collections.abc import Callable, Iterator
from pathlib import Path
from typing import Any

import pytest
from afford.api import Settings, create_app
from api_helpers import AUTH, TOKEN, LocalPostgres
from fastapi.testclient import TestClient
from sqlalchemy import create_engine, text
from sqlalchemy.engine import make_url

BACKENDS = ["sqlite", "postgresql"]


@pytest.fixture(scope="session")
def postgres_url() -> Iterator[str]:
    """URL of a PostgreSQL server's ``postgres`` database (to create test databases in)."""
    url = os.environ.get("AFFORD_TEST_POSTGRES_URL")
    local = None
    if not url:
        local = LocalPostgres()
        url = local.start()
        if url is None:
            why = f"PostgreSQL could not start: {local.why}"
            if os.environ.get("CI") == "true":
                pytest.fail(why + " (CI=true: the PostgreSQL tests must run)")
            pytest.skip(why)
    yield url
    if local is not None:
        local.stop()


def new_database(base_url: str) -> tuple[str, Callable[[], None]]:
    """A fresh database on the server of ``base_url``: (its URL, a function dropping it)."""
    name = f"afford_{uuid.uuid4().hex[:12]}"
    admin = create_engine(base_url, isolation_level="AUTOCOMMIT")
    with admin.connect() as c:
        c.execute(text(f'CREATE DATABASE "{name}"'))

    def drop() -> None:
        with admin.connect() as c:
            c.execute(text(f'DROP DATABASE IF EXISTS "{name}" WITH (FORCE)'))
        admin.dispose()

    url = make_url(base_url).set(database=name).render_as_string(hide_password=False)
    return url, drop


@pytest.fixture(params=BACKENDS)
def db_url(request: pytest.FixtureRequest, tmp_path: Path) -> Iterator[str]:
    if request.param == "sqlite":
        yield f"sqlite:///{tmp_path / 'afford.db'}"
        return
    url, drop = new_database(request.getfixturevalue("postgres_url"))
    yield url
    drop()


@pytest.fixture
def settings(db_url: str, tmp_path: Path) -> Settings:
    return Settings(db_url=db_url, data_dir=tmp_path / "data", token=TOKEN, run_jobs=False)


@pytest.fixture
def make_client(settings: Settings) -> Iterator[Callable[..., TestClient]]:
    """``make_client(**changes)``: a started TestClient for ``settings`` with ``changes``."""
    opened: list[TestClient] = []

    def make(**changes: Any) -> TestClient:
        import dataclasses

        client = TestClient(create_app(dataclasses.replace(settings, **changes)))
        client.__enter__()
        opened.append(client)
        return client

    yield make
    for c in reversed(opened):
        c.__exit__(None, None, None)


@pytest.fixture
def client(make_client: Callable[..., TestClient]) -> TestClient:
    """A client on a service without the extraction worker (jobs stay queued)."""
    return make_client()


@pytest.fixture
def seeded(client: TestClient) -> int:
    """A ready scene of 50 synthetic primitives (80 hypotheses), inserted without extraction."""
    from afford.api.storage.seed import insert_scene, synthetic_doc

    service = client.app.state.service
    compiled = service.rules.get(service.db)
    doc = synthetic_doc(50, compiled.ruleset)
    return insert_scene(
        service.db, doc, name="grid", ruleset=compiled.name, ruleset_version=compiled.version
    )


__all__ = ["AUTH"]
