"""Storage: SQLAlchemy models (`models`), engine and sessions (`db`), queries (`repo`)."""

from .db import Database

__all__ = ["Database"]
