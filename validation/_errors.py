"""Errors of :mod:`afford.validation`: bad input, named by file and line or field."""

from __future__ import annotations

from afford.errors import AffordError

__all__ = ["SeriesError", "ValidationInputError"]


class ValidationInputError(AffordError):
    """Bad input to validation (a plan, evidence record or state file): the message names the
    file and the field or line."""


class SeriesError(ValidationInputError):
    """A force series that cannot be used as evidence: unreadable, too short for the windows,
    non-monotonic time, mostly NaN. Never counted as evidence."""
