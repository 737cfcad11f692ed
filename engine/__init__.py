"""afford.engine: rule files -> checked, compiled rule sets -> affordance hypotheses.

The language is described in ``docs/rules.md``; the grammar is ``grammar.lark`` (LALR). Importing
this package never imports open3d, nor numpy: parsing and checking need neither (``afford rules
check`` starts in about the time of ``afford --version``); the evaluation (`evaluate`,
`evaluate_masks`, `explain`, their `Hypothesis` and `Explanation`) is imported when first named,
and imports numpy.
"""

from __future__ import annotations

import importlib
import os
import threading
from typing import TYPE_CHECKING, Any

from ._ast import RuleFile, Span
from ._check import RuleSet, check_and_compile
from ._diagnostics import CODES, Diagnostic, EngineInputError, RuleError
from ._format import format_file
from ._ontology import Ontology
from ._parser import parse_rules

if TYPE_CHECKING:
    from ._eval import Hypothesis, evaluate, evaluate_masks
    from ._explain import Explanation, explain

PathLike = str | os.PathLike[str]

#: the names this package takes from its evaluation modules (numpy), imported when first named
_EVALUATION = {
    "Hypothesis": "_eval",
    "evaluate": "_eval",
    "evaluate_masks": "_eval",
    "Explanation": "_explain",
    "explain": "_explain",
}


def __getattr__(name: str) -> Any:
    """`evaluate`, `explain` and their result classes, imported on first use (PEP 562)."""
    module = _EVALUATION.get(name)
    if module is None:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    value = getattr(importlib.import_module(f"{__name__}.{module}"), name)
    globals()[name] = value
    return value


def load_rules(path: PathLike) -> RuleSet:
    """Parse, check and compile the rule file at ``path`` (with its includes).

    Raises
    ------
    RuleError
        If any error is found; ``exc.diagnostics`` lists them all (warnings too).
    """
    ruleset, diags = check_and_compile(path)
    if ruleset is None:
        raise RuleError(diags)
    return ruleset


def load_rules_text(text: str, name: str = "<string>") -> RuleSet:
    """`load_rules` for text in memory (includes resolve relative to the working directory)."""
    ruleset, diags = check_and_compile(text=text, name=name)
    if ruleset is None:
        raise RuleError(diags)
    return ruleset


def check_rules(path: PathLike) -> list[Diagnostic]:
    """Every diagnostic (errors, then warnings) for the rule file at ``path``; empty if clean."""
    return check_and_compile(path)[1]


def check_rules_text(text: str, name: str = "<string>") -> list[Diagnostic]:
    """`check_rules` for text in memory."""
    return check_and_compile(text=text, name=name)[1]


def format_rules(text: str, name: str = "<string>") -> str:
    """Canonical formatting of rule text; raises `RuleError` on a syntax error."""
    return format_file(parse_rules(text, name), text)


class RuleSetHolder:
    """The active rule set of a long-running service, replaced atomically.

    `reload` checks the new file first and swaps only if it has no errors; otherwise the old
    rule set stays active and the diagnostics are raised (`RuleError`) or returned.
    """

    def __init__(self, ruleset: RuleSet | None = None) -> None:
        self._lock = threading.Lock()
        self._ruleset = ruleset

    @classmethod
    def from_path(cls, path: PathLike) -> RuleSetHolder:
        return cls(load_rules(path))

    @property
    def ruleset(self) -> RuleSet:
        """The active rule set (RuntimeError if none was ever loaded)."""
        rs = self._ruleset
        if rs is None:
            raise RuntimeError("no rule set loaded")
        return rs

    def reload(self, path: PathLike, *, raise_on_error: bool = True) -> list[Diagnostic]:
        """Load ``path``; replace the active rule set only if it checks clean.

        Returns the diagnostics (warnings on success). On errors, raises `RuleError` (or returns
        the diagnostics when ``raise_on_error=False``) and keeps the previous rule set.
        """
        ruleset, diags = check_and_compile(path)
        if ruleset is None:
            if raise_on_error:
                raise RuleError(diags)
            return diags
        with self._lock:
            self._ruleset = ruleset
        return diags


__all__ = [
    "CODES",
    "Diagnostic",
    "EngineInputError",
    "Explanation",
    "Hypothesis",
    "Ontology",
    "RuleError",
    "RuleFile",
    "RuleSet",
    "RuleSetHolder",
    "Span",
    "check_rules",
    "check_rules_text",
    "evaluate",
    "evaluate_masks",
    "explain",
    "format_rules",
    "load_rules",
    "load_rules_text",
    "parse_rules",
]
