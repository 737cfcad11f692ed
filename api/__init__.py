"""afford.api: the HTTP service (FastAPI) over the same functions the CLI calls.

``create_app(Settings(...))`` builds the app; ``afford serve`` runs it under uvicorn. Routes live
in ``routers/`` (one per resource, under ``/v1``), request and response models in ``schemas``,
storage (SQLAlchemy 2 models, repository functions, Alembic migrations) in ``storage/`` and
``migrations/``. See ``docs/service.md``.
"""

from .app import create_app
from .errors import ServiceConfigError
from .settings import Settings

__all__ = ["ServiceConfigError", "Settings", "create_app"]
