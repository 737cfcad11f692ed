"""The one error of this package: a bad expectation file, named by file, line and field."""

from __future__ import annotations

import os

from afford.errors import AffordError

__all__ = ["ExpectationError", "SceneError", "UsageError"]


class ExpectationError(AffordError):
    """An expectation file (or its use) that cannot be run.

    ``str(exc)`` is ``file:line: field: what``; the CLI prints it as one line with exit status 2.
    """

    def __init__(
        self, file: str | os.PathLike[str], line: int | None, field: str | None, what: str
    ) -> None:
        self.file = str(file)
        self.line = line
        self.field = field
        self.what = what
        where = self.file if line is None else f"{self.file}:{line}"
        super().__init__(f"{where}: {field}: {what}" if field else f"{where}: {what}")


class UsageError(AffordError):
    """A command-line or API argument that cannot work (``--jobs 0``, ``--ray`` without Ray)."""


class SceneError(AffordError):
    """A scene that exists but cannot be extracted (its loader's one-line message)."""
