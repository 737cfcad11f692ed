"""Load (with includes), check and compile rule files into a `RuleSet`: `check_and_compile`.

One pass gathers every problem (miniwdl style); each expression is typed and, at the same time,
compiled into a numpy function over per-property columns, so a clean check *is* the compiled
form (numpy itself is imported only when a rule set is first evaluated). The stages, each in
its own module:

- `afford.engine._loading`: read the root file and its includes (parsed trees cached by content);
- `afford.engine._gather`: gather the definitions of all files, check the class hierarchy;
- `afford.engine._typecheck`, `_conditions`: type every expression into a `Typed` node
  (`afford.engine._nodes`);
- `afford.engine._compile`: compile clauses and validation lines into the model of
  `afford.engine._model` (`RuleSet`, `CompiledAffordance`, ...).
"""

from __future__ import annotations

import os
from pathlib import Path

from ._compile import Compiler
from ._diagnostics import Diagnostic
from ._loading import _PARSED, load_files
from ._model import CompiledAffordance, CompiledClause, Leaf, RuleSet
from ._parser import no_gc

__all__ = [
    "_PARSED",  # the parse cache (tests and the bench clear it for cold loads)
    "CompiledAffordance",
    "CompiledClause",
    "Leaf",
    "RuleSet",
    "check_and_compile",
]


def _sort(diags: list[Diagnostic]) -> list[Diagnostic]:
    return sorted(diags, key=lambda d: (d.severity != "error", d.file, d.line, d.col))


def check_and_compile(
    path: str | os.PathLike[str] | None = None, *, text: str | None = None, name: str = "<string>"
) -> tuple[RuleSet | None, list[Diagnostic]]:
    """Load ``path`` (or ``text``), check it; returns (rule set or None on errors, diagnostics)."""
    with no_gc():
        return _check_and_compile(path, text, name)


def _check_and_compile(
    path: str | os.PathLike[str] | None, text: str | None, name: str
) -> tuple[RuleSet | None, list[Diagnostic]]:
    lines: dict[str, list[str]] = {}
    diags: list[Diagnostic] = []
    if text is None:
        assert path is not None  # check_and_compile: a path or a text
        root = Path(path)
    else:
        root = Path(name)
    files = load_files(root, text, lines, diags)
    if not files or any(d.severity == "error" for d in diags):
        return None, _sort(diags)
    checker = Compiler(files, lines, diags)
    ruleset = checker.run(files[-1].display)  # types and compiles; evaluates nothing (no numpy)
    diags = _sort(diags)
    # de-duplicate (a constant used from several places reports its own error once)
    uniq = list(dict.fromkeys(diags))
    if any(d.severity == "error" for d in uniq):
        return None, uniq
    return RuleSet(
        ruleset.path,
        ruleset.files,
        ruleset.affordances,
        ruleset.ontology,
        ruleset.robot,
        ruleset.constants,
        tuple(uniq),
    ), uniq
