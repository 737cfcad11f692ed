"""Errors of the service's own configuration (bad ``--db``, unreadable token file, ...)."""

from __future__ import annotations

from afford.errors import AffordError


class ServiceConfigError(AffordError):
    """The service cannot start as configured; the message names the option and what is wrong."""
