"""Files shipped with afford: the built-in rule files (``rules/`` in the source tree)."""

from __future__ import annotations

from pathlib import Path

#: the rule file ``afford extract`` and ``afford demo`` use without ``--rules``: Table I
#: (``table1.aff``, as the paper prints it) with the changes we found necessary
DEFAULT_RULES = "whole_body.aff"


def builtin_rules(name: str = DEFAULT_RULES) -> Path:
    """Path of a shipped rule file, e.g. ``"whole_body.aff"`` or ``"robots/talos.aff"``.

    Works from the source tree (editable install) and from an installed wheel alike.
    Raises FileNotFoundError naming the file when it is not shipped.
    """
    from importlib import resources  # 10-20 ms of imports that `afford extract --rules` skips

    path = Path(str(resources.files("afford.rules").joinpath(name)))
    if not path.is_file():
        raise FileNotFoundError(f"no built-in rule file {name!r} (looked in {path.parent})")
    return path


def default_rules_path() -> Path | None:
    """The built-in `DEFAULT_RULES` file, or None when it or :mod:`afford.engine` is missing."""
    try:
        path = builtin_rules(DEFAULT_RULES)
    except FileNotFoundError:
        return None
    try:
        from afford import engine
    except ImportError:
        return None
    if not (hasattr(engine, "load_rules") and hasattr(engine, "evaluate")):
        return None
    return path
