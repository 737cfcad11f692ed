"""afford.api: the HTTP service (FastAPI) over the same functions the CLI calls.

``create_app(Settings(...))`` builds the app; ``afford serve`` runs it under uvicorn. Routes live
in ``routers/`` (one per resource, under ``/v1``), request and response models in ``schemas``,
storage (SQLAlchemy 2 models, repository functions, Alembic migrations) in ``storage/`` and
``migrations/``. See ``docs/service.md``.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any

if TYPE_CHECKING:
    from .app import create_app
    from .errors import ServiceConfigError
    from .settings import Settings

__all__ = ["ServiceConfigError", "Settings", "create_app"]


def __getattr__(name: str) -> Any:
    """Imported on first use: the extraction process imports `afford.api.extract_worker`
    without FastAPI, SQLAlchemy and the routers."""
    if name == "create_app":
        from .app import create_app

        return create_app
    if name == "ServiceConfigError":
        from .errors import ServiceConfigError

        return ServiceConfigError
    if name == "Settings":
        from .settings import Settings

        return Settings
    raise AttributeError(f"module 'afford.api' has no attribute {name!r}")
