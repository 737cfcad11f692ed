"""Alembic environment: run by `afford.api.storage.Database.upgrade` on its own connection."""

from afford.api.storage.models import Base
from alembic import context

config = context.config
connection = config.attributes.get("connection")
if connection is None:  # pragma: no cover - only the service runs these migrations
    raise RuntimeError("afford migrations run through afford.api.storage.Database.upgrade")
context.configure(connection=connection, target_metadata=Base.metadata, render_as_batch=True)
with context.begin_transaction():
    context.run_migrations()
