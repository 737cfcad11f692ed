"""The service's named rule sets: seeded from ``--rules``, replaced by ``PUT /v1/rulesets/NAME``.

The text of each rule set lives in the database (table ``rulesets``, with a version that counts
replacements); compiled `afford.engine.RuleSet` objects are cached per (name, version). Includes
resolve against the folder of the seed files (``--rules`` DIR, the FILE's folder, or the built-in
rules), so ``include "ontology.aff"`` works in a rule set sent over HTTP too.
"""

from __future__ import annotations

import dataclasses
import hashlib
import re
import threading
from dataclasses import dataclass
from pathlib import Path

from afford import engine
from sqlalchemy import select

from .errors import ServiceConfigError
from .storage import Database
from .storage.models import Ruleset, utcnow

NAME_RE = re.compile(r"^[A-Za-z0-9_][A-Za-z0-9_.-]{0,63}$")


def sha256(text: str) -> str:
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


@dataclass(frozen=True)
class Compiled:
    name: str
    version: int
    ruleset: engine.RuleSet
    diagnostics: tuple[engine.Diagnostic, ...]
    text: str  # the source (the extraction process compiles it again)


class RuleRegistry:
    """Rule set texts from the database, compiled on first use."""

    def __init__(self, rules: Path | None) -> None:
        if rules is None:
            from afford.resources import builtin_rules

            seed = builtin_rules()  # whole_body.aff: Table I with our changes
            self.base_dir, self.seeds = seed.parent, [seed]
        elif rules.is_dir():
            self.base_dir = rules
            self.seeds = sorted(p for p in rules.glob("*.aff") if p.is_file())
            if not self.seeds:
                raise ServiceConfigError(f"--rules {rules}: the folder has no .aff file")
        elif rules.is_file():
            self.base_dir, self.seeds = rules.parent, [rules]
        else:
            raise ServiceConfigError(f"--rules {rules}: no such file or folder")
        self.default: str | None = None
        self._lock = threading.Lock()
        self._cache: dict[str, Compiled] = {}

    def compile(
        self, name: str, text: str
    ) -> tuple[engine.RuleSet | None, list[engine.Diagnostic]]:
        """Check and compile ``text`` as rule set ``name`` (diagnostics name ``NAME.aff``)."""
        virtual = self.base_dir / f"{name}.aff"
        try:
            ruleset = engine.load_rules_text(text, str(virtual))
        except engine.RuleError as exc:
            return None, [self._relative(d) for d in exc.diagnostics]
        return ruleset, [self._relative(d) for d in ruleset.diagnostics]

    def _relative(self, d: engine.Diagnostic) -> engine.Diagnostic:
        base = str(self.base_dir).rstrip("/") + "/"
        return dataclasses.replace(
            d, file=d.file[len(base) :] if d.file.startswith(base) else d.file
        )

    def seed(self, db: Database, *, store: bool = True) -> None:
        """Load the seed files; a rule set replaced over HTTP keeps the database's version.

        ``store=False`` (a worker of ``afford serve --workers N``, whose parent stored them)
        only checks them and picks the default rule set.
        """
        with_affordances: list[str] = []
        for path in self.seeds:
            name = path.stem
            if not NAME_RE.match(name):
                raise ServiceConfigError(f"{path}: rule set name {name!r} is not [A-Za-z0-9_.-]")
            text = path.read_text(encoding="utf-8")
            ruleset, diags = self.compile(name, text)
            if ruleset is None:
                shown = "\n".join(str(d) for d in diags if d.severity == "error")
                raise ServiceConfigError(f"{path}: the rule file has errors:\n{shown}")
            if ruleset.affordances:
                with_affordances.append(name)
            if not store:
                continue
            with db.write() as s:
                row = s.get(Ruleset, name)
                if row is None:
                    s.add(
                        Ruleset(name=name, version=1, text=text, sha256=sha256(text), source="file")
                    )
                elif row.source == "file" and row.text != text:
                    row.text, row.sha256 = text, sha256(text)
                    row.version += 1
                    row.updated_at = utcnow()
        if not with_affordances:
            raise ServiceConfigError("--rules: no rule file defines an affordance")
        self.default = with_affordances[0]

    def get(self, db: Database, name: str | None = None) -> Compiled | None:
        """The compiled current version of ``name`` (default rule set if None); None if unknown."""
        name = name or self.default
        if name is None:
            return None
        with db.read() as s:
            row = s.execute(
                select(Ruleset.version, Ruleset.text).where(Ruleset.name == name)
            ).first()
        if row is None:
            return None
        with self._lock:
            hit = self._cache.get(name)
            if hit is not None and hit.version == row.version:
                return hit
        ruleset, diags = self.compile(name, row.text)
        if ruleset is None:  # cannot happen: only clean texts are stored
            raise RuntimeError(f"stored rule set {name} v{row.version} does not compile")
        compiled = Compiled(name, row.version, ruleset, tuple(diags), row.text)
        with self._lock:
            self._cache[name] = compiled
        return compiled

    def remember(self, compiled: Compiled) -> None:
        with self._lock:
            self._cache[compiled.name] = compiled
