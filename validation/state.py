"""The validation state file: every hypothesis' belief with its full evidence history, and
the reliability of instantiated OACs.

``{"schema": "afford.validation-state/1", "hypotheses": {ID: Belief}, "oacs": {ID: {...}}}``.
Written atomically: a temporary file beside the target, flushed and fsync'ed, then renamed over
it (``os.replace``) and the directory fsync'ed, so a crash leaves the old file or the new one,
never half a file. Two processes writing one state file at once are not arbitrated (last
rename wins); the HTTP service keeps its state in a database instead.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

from ._errors import ValidationInputError
from .confidence import Belief

__all__ = [
    "STATE_SCHEMA",
    "ValidationState",
    "load_state",
    "read_json",
    "save_state",
    "write_json_atomic",
]

STATE_SCHEMA = "afford.validation-state/1"


@dataclass(frozen=True, slots=True)
class ValidationState:
    """Beliefs by hypothesis id and OAC reliability records by OAC id."""

    hypotheses: Mapping[str, Belief] = field(default_factory=dict)
    oacs: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)

    def with_belief(self, belief: Belief) -> ValidationState:
        return replace(self, hypotheses={**self.hypotheses, belief.hypothesis: belief})

    def with_oac(self, oac_id: str, record: Mapping[str, Any]) -> ValidationState:
        return replace(self, oacs={**self.oacs, oac_id: dict(record)})

    def to_json(self) -> dict[str, Any]:
        return {
            "schema": STATE_SCHEMA,
            "hypotheses": {k: b.to_json() for k, b in sorted(self.hypotheses.items())},
            "oacs": {k: dict(v) for k, v in sorted(self.oacs.items())},
        }

    @classmethod
    def from_json(cls, d: Any, *, source: str = "state") -> ValidationState:
        if not isinstance(d, Mapping):
            raise ValidationInputError(f"{source}: expected a JSON object")
        if d.get("schema") != STATE_SCHEMA:
            raise ValidationInputError(
                f"{source}: field 'schema': expected {STATE_SCHEMA!r}, got {d.get('schema')!r}"
            )
        hyps, oacs = d.get("hypotheses", {}), d.get("oacs", {})
        if not isinstance(hyps, Mapping) or not isinstance(oacs, Mapping):
            raise ValidationInputError(f"{source}: 'hypotheses' and 'oacs' must be objects")
        beliefs = {}
        for k, v in hyps.items():
            b = Belief.from_json(v, source=f"{source}: hypotheses.{k}")
            if b.hypothesis != k:
                raise ValidationInputError(f"{source}: hypotheses.{k} holds {b.hypothesis!r}")
            beliefs[k] = b
        for k, v in oacs.items():
            if not isinstance(v, Mapping):
                raise ValidationInputError(f"{source}: oacs.{k}: expected an object")
        return cls(beliefs, {k: dict(v) for k, v in oacs.items()})


def read_json(path: str | Path) -> Any:
    """Parse a JSON file; errors name the file, line and column."""
    p = Path(path)
    try:
        text = p.read_text(encoding="utf-8")
    except OSError as exc:
        raise ValidationInputError(f"{p}: cannot read: {exc.strerror or exc}") from None
    except UnicodeDecodeError as exc:
        raise ValidationInputError(f"{p}: not UTF-8 text (byte {exc.start})") from None
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValidationInputError(
            f"{p}:{exc.lineno}:{exc.colno}: invalid JSON: {exc.msg}"
        ) from None


def load_state(path: str | Path) -> ValidationState:
    """The state in ``path``; an empty state when the file does not exist yet."""
    p = Path(path)
    if not p.exists():
        return ValidationState()
    return ValidationState.from_json(read_json(p), source=str(p))


def write_json_atomic(path: str | Path, doc: Any) -> None:
    """Write ``doc`` as JSON to ``path`` atomically (temp file beside it, fsync, rename)."""
    p = Path(path)
    text = json.dumps(doc, indent=1, allow_nan=False) + "\n"
    fd, tmp = tempfile.mkstemp(prefix=f".{p.name}.", suffix=".tmp", dir=p.parent or ".")
    try:
        with os.fdopen(fd, "w", encoding="utf-8") as fh:
            fh.write(text)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, p)
    except BaseException:
        try:
            os.unlink(tmp)
        except FileNotFoundError:
            pass
        raise
    try:
        dfd = os.open(p.parent or ".", os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(dfd)
    except OSError:
        pass
    finally:
        os.close(dfd)


def save_state(state: ValidationState, path: str | Path) -> None:
    """Write the state file atomically."""
    write_json_atomic(path, state.to_json())
