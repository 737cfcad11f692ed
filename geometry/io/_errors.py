"""Errors raised by the scene readers: one line naming the file, the line and the field."""

from __future__ import annotations

from os import PathLike

from afford.errors import AffordError

__all__ = ["SceneReadError", "UnitsError"]


class SceneReadError(AffordError):
    """An input that cannot be read as a scene.

    ``str(err)`` is one line, ``"<path>: line <line> (<field>): <message>"``, e.g.
    ``scan.pcd: line 7 (VIEWPOINT): PCD VIEWPOINT must be 7 finite numbers ...``; the line part
    is left out when unknown, the field part when unknown or when the message already names it.
    ``path``, ``line``, ``field`` and ``message`` stay available as attributes.

    Parameters
    ----------
    path : str or path-like
        The file or folder that was being read.
    message : str
        What is wrong, in plain words (a single line; newlines are replaced by spaces).
    line : int, optional
        1-based line of the file (header line of a PCD/PLY, row of a text cloud).
    field : str, optional
        The header keyword, manifest key or point field concerned.
    """

    def __init__(
        self,
        path: str | PathLike[str],
        message: str,
        *,
        line: int | None = None,
        field: str | None = None,
    ) -> None:
        self.path = str(path)
        self.message = " ".join(str(message).split())
        self.line = line
        self.field = field
        super().__init__(self.__str__())

    def __str__(self) -> str:
        where = self.path if self.line is None else f"{self.path}: line {self.line}"
        if self.field and self.field not in self.message:
            where += f" ({self.field})"
        return f"{where}: {self.message}"

    def __reduce__(self):  # keep keyword-only arguments through pickling
        return (_rebuild, (type(self), self.path, self.message, self.line, self.field))


def _rebuild(cls, path, message, line, field):
    return cls(path, message, line=line, field=field)


class UnitsError(SceneReadError):
    """Coordinates that look like millimetres (or another non-metre unit); pass ``--scale``."""
