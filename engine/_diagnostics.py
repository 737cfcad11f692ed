"""Diagnostics (``file:line:col: error[code]: message`` + source line + caret) and `RuleError`."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Literal

from afford.errors import AffordError

from ._ast import Span

Severity = Literal["error", "warning"]

#: Every diagnostic code, with a one-line summary; docs/rules.md has a section per code.
CODES: dict[str, str] = {
    "syntax-error": "the text does not follow the grammar",
    "unknown-name": "a constant, property, robot field, class, strategy or key that does not exist",
    "wrong-shape": "a property used on a shape that does not have it (`radius` on a plane)",
    "unit-mismatch": "quantities of different dimensions compared, added or assigned",
    "type-mismatch": "a condition where a quantity is expected, or the reverse",
    "empty-range": "a range `in [lo, hi]` with lo > hi",
    "duplicate-definition": "a constant, affordance, class, robot, key or clause defined twice",
    "unused-const": "a constant that no rule uses (warning)",
    "not-constant": "a constant or robot field that depends on a primitive's properties",
    "cyclic-definition": "constants or classes defined in terms of themselves",
    "bad-override": "an `override` of a constant not defined in an included file",
    "strategy-mismatch": "a validation strategy that does not fit the affordance",
    "missing-validation": "an affordance without a `validate` line (warning)",
    "bad-confidence": "a confidence policy outside 0 <= refuted < prior < validated <= 1",
    "parent-mismatch": "an affordance whose parent differs from its class declaration",
    "include-not-found": "an `include` naming a file that cannot be read",
    "include-cycle": "files that include each other",
    "invalid-value": "a value that cannot be computed (division by zero) or is out of range",
}


@dataclass(frozen=True, slots=True)
class Diagnostic:
    """One problem found in a rule file.

    ``str(d)`` is ``file:line:col: severity[code]: message``, then the source line and a caret
    line under the offending text (when the source is known).
    """

    file: str
    line: int
    col: int
    severity: Severity
    code: str
    message: str
    source_line: str | None = None
    end_col: int | None = None

    @property
    def header(self) -> str:
        """The first line only."""
        return f"{self.file}:{self.line}:{self.col}: {self.severity}[{self.code}]: {self.message}"

    def __str__(self) -> str:
        if self.source_line is None:
            return self.header
        src = self.source_line.rstrip("\n").expandtabs(1)
        width = 1
        if self.end_col is not None and self.end_col > self.col:
            width = self.end_col - self.col
        width = max(1, min(width, max(1, len(src) - self.col + 1)))
        return f"{self.header}\n    {src}\n    {' ' * (self.col - 1)}{'^' * width}"

    def to_json(self) -> dict[str, object]:
        """A plain dict, for the service."""
        return {
            "file": self.file,
            "line": self.line,
            "col": self.col,
            "severity": self.severity,
            "code": self.code,
            "message": self.message,
        }


def make_diagnostic(
    span: Span, severity: Severity, code: str, message: str, lines: dict[str, list[str]]
) -> Diagnostic:
    """Build a diagnostic at ``span``, with its source line when the file's text is known."""
    assert code in CODES, code
    src = lines.get(span.file)
    source_line = src[span.line - 1] if src is not None and 0 < span.line <= len(src) else None
    end_col = span.end_col if span.end_line == span.line else None
    return Diagnostic(span.file, span.line, span.col, severity, code, message, source_line, end_col)


class RuleError(AffordError):
    """A rule file that cannot be loaded: carries every `Diagnostic` found (errors first)."""

    def __init__(self, diagnostics: list[Diagnostic]) -> None:
        self.diagnostics = list(diagnostics)
        errors = [d for d in self.diagnostics if d.severity == "error"] or self.diagnostics
        first = errors[0].header if errors else "invalid rule file"
        more = f" (and {len(errors) - 1} more)" if len(errors) > 1 else ""
        super().__init__(first + more)

    def render(self) -> str:
        """Every diagnostic, with its caret lines."""
        return "\n".join(str(d) for d in self.diagnostics)


class EngineInputError(AffordError):
    """Bad input to `evaluate` / `explain` (unknown primitive id, wrong `extra` column...)."""
