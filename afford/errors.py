"""The one error base class of afford.

Every error afford raises for bad input — an unreadable cloud, a rule file with a typo, a force
series too short to decide, an expectation file with an unknown key — derives from
:class:`AffordError`, and its message names the file and the line or field. The command line
prints such an error as one line ``afford: error: <message>`` and exits with status 2; anything
else that escapes is a bug in afford and is reported as one.

:class:`AffordError` subclasses :class:`ValueError`, so code written against the older
per-module error types (``except ValueError``) keeps working.
"""

from __future__ import annotations

__all__ = ["AffordError"]


class AffordError(ValueError):
    """Bad input to afford: the message says which file, line or field, and what is wrong."""
