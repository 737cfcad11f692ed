"""Alembic migrations of the service schema (package data)."""
