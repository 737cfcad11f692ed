"""The application factory: ``create_app(settings)`` → a FastAPI app with every ``/v1`` router.

At start (lifespan) the app opens the database and upgrades its schema (or refuses with a clear
message, `ServiceConfigError`), removes stale upload temp files and scene folders that no row
references (a server killed mid-upload leaves them), seeds the rule sets and starts the
extraction worker. ``/docs`` (Swagger UI) and ``/redoc`` are served from bundled assets only.
"""

from __future__ import annotations

import contextlib
import logging
import shutil
from collections.abc import AsyncIterator
from pathlib import Path

import afford
from fastapi import FastAPI
from fastapi_offline import FastAPIOffline

from . import problems
from .deps import Service
from .errors import ServiceConfigError
from .fast_read import FastRead
from .jobs import JobRunner
from .routers import (
    health,
    hypotheses,
    jobs,
    oacs,
    ontology,
    rulesets,
    scenes,
    validations,
    viewer,
)
from .rules import RuleRegistry
from .schemas import ProblemOut
from .settings import Settings
from .storage import Database, repo

log = logging.getLogger("afford.api")

DESCRIPTION = """Affordance hypotheses of recorded scenes, confidence updates from the robot's
validations, and Object-Action Complexes (Kaiser, Asfour et al., Humanoids 2015).

Writes need `Authorization: Bearer <token>`; reads too unless the server runs with
`--public-read`. Errors are RFC 9457 problem details (`application/problem+json`)."""


def _prepare_data(data_dir: Path) -> tuple[Path, Path]:
    scenes_dir, tmp_dir = data_dir / "scenes", data_dir / "tmp"
    try:
        scenes_dir.mkdir(parents=True, exist_ok=True)
        if tmp_dir.exists():
            shutil.rmtree(tmp_dir)  # uploads a stopped server never finished
        tmp_dir.mkdir()
    except OSError as exc:
        raise ServiceConfigError(f"--data {data_dir}: {exc.strerror or exc}") from None
    return scenes_dir, tmp_dir


def _remove_orphans(db: Database, scenes_dir: Path) -> None:
    with db.read() as s:
        known = repo.scene_keys(s)
    for entry in scenes_dir.iterdir():
        if entry.name not in known:
            log.warning("removing %s: no scene was registered for it", entry)
            shutil.rmtree(entry, ignore_errors=True) if entry.is_dir() else entry.unlink()


def open_service(settings: Settings, *, primary: bool = True) -> Service:
    """Database upgraded, folders cleaned, rule sets seeded: everything but the worker.

    ``primary=False`` opens the service of one of ``afford serve --workers N``'s processes,
    after the parent opened the primary one: the same database, folders and rule sets, but no
    schema upgrade, no clean-up of the upload folder (a sibling may be receiving into it), no
    seeding and no job runner (the parent runs the jobs).
    """
    if primary:
        scenes_dir, tmp_dir = _prepare_data(settings.data_dir)
    else:
        scenes_dir, tmp_dir = settings.data_dir / "scenes", settings.data_dir / "tmp"
    db = Database(settings.db_url, sqlite_synchronous=settings.sqlite_synchronous)
    try:
        revision = db.upgrade() if primary else db.revision()
        rules = RuleRegistry(settings.rules)
        if primary:
            _remove_orphans(db, scenes_dir)
        rules.seed(db, store=primary)
    except BaseException:
        db.dispose()
        raise
    runner = JobRunner(db, rules, scenes_dir) if settings.run_jobs and primary else None
    return Service(settings, db, rules, runner, scenes_dir, tmp_dir, revision)


def create_app(settings: Settings) -> FastAPI:
    """A FastAPI app serving ``settings``; the database opens when the app starts."""

    @contextlib.asynccontextmanager
    async def lifespan(app: FastAPI) -> AsyncIterator[None]:
        service = getattr(app.state, "preopened", None) or open_service(settings)
        app.state.service = service
        if service.runner is not None:
            service.runner.start()
        try:
            yield
        finally:
            if service.runner is not None:
                service.runner.stop()
            service.db.dispose()

    app = FastAPIOffline(
        title="afford",
        version=afford.__version__,
        description=DESCRIPTION,
        lifespan=lifespan,
        static_url="/docs/assets",
        favicon_url=None,
    )
    app.state.settings = settings
    problems.install(app)
    app.add_middleware(FastRead)  # the hot list of hypotheses below the framework
    for module in (health, scenes, jobs, hypotheses, validations, oacs, rulesets, ontology):
        app.include_router(module.router, prefix="/v1")
    app.include_router(viewer.router)  # GET /: the viewer page
    _add_problem_schema(app)
    return app


def _add_problem_schema(app: FastAPI) -> None:
    """``#/components/schemas/Problem`` in the OpenAPI document (the routes reference it)."""
    base = app.openapi

    def openapi() -> dict:
        if app.openapi_schema is None:
            schema = base()
            comps = schema.setdefault("components", {}).setdefault("schemas", {})
            comps["Problem"] = ProblemOut.model_json_schema()
            app.openapi_schema = schema
        return app.openapi_schema

    app.openapi = openapi  # type: ignore[method-assign]
