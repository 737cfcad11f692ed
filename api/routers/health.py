"""``GET /v1/health``."""

from __future__ import annotations

import afford
from fastapi import APIRouter

from ..deps import ServiceDep
from ..schemas import Health

router = APIRouter(tags=["health"])


@router.get("/health", response_model=Health)
def health(service: ServiceDep) -> Health:
    """Liveness: the service answers and its database schema is current (no token needed)."""
    return Health(
        status="ok",
        version=afford.__version__,
        database=service.db.dialect,  # type: ignore[arg-type]
        schema_revision=service.schema_revision,
    )
