"""Files shipped with afford: the built-in rule files (``rules/`` in the source tree)."""

from __future__ import annotations

from importlib import resources
from pathlib import Path


def builtin_rules(name: str = "table1.aff") -> Path:
    """Path of a shipped rule file, e.g. ``"table1.aff"`` or ``"robots/talos.aff"``.

    Works from the source tree (editable install) and from an installed wheel alike.
    Raises FileNotFoundError naming the file when it is not shipped.
    """
    path = Path(str(resources.files("afford.rules").joinpath(name)))
    if not path.is_file():
        raise FileNotFoundError(f"no built-in rule file {name!r} (looked in {path.parent})")
    return path
