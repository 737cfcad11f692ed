"""The compiled form of a rule set: what a clean check produces and `evaluate` runs.

Every class here is immutable; a reload builds a new `RuleSet`. The checker builds these through
`syntax.maker` constructors (``new_*``): they are made once per clause and validation line of a
large file, and the positional maker costs less than the frozen dataclass ``__init__``.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from typing import Any

from . import _ast as syntax
from ._diagnostics import Diagnostic
from ._format import expr_text
from ._ontology import Ontology
from ._units import Dim

#: per-property columns of one shape (``"n"``, ``"up"``, ``"area"``, ...), see `build_columns`
Columns = dict[str, Any]
#: what a condition measured, by leaf index (for explanations); None when not traced
Trace = dict[int, tuple]
#: a compiled clause or direction: ``fn(columns, trace)``
CompiledFn = Callable[[Columns, Trace | None], Any]


def _cached_text(node_field: str) -> property:
    """``text``: the canonical source text of the node in ``node_field``, worked out once.

    Kept in the ``text_`` slot (the classes are slotted: a ``cached_property`` needs an instance
    ``__dict__``, one more object per condition for the garbage collector to scan).
    """

    def text(self) -> str:
        t = self.text_
        if t is None:
            t = expr_text(getattr(self, node_field))
            object.__setattr__(self, "text_", t)
        return t

    return property(text, doc="Canonical source text of the condition.")


@dataclass(frozen=True, slots=True)
class Leaf:
    """One elementary condition, as recorded for explanations."""

    index: int
    node: syntax.Expr
    kind: str  # compare | range | direction | bool
    dim: Dim
    negated: bool
    line: int
    op: str = ""
    text_: str | None = field(default=None, compare=False, repr=False)

    text = _cached_text("node")


@dataclass(frozen=True, slots=True)
class CompiledValidation:
    """A ``validate`` clause compiled for one shape."""

    strategy: str
    action: str
    along_text: str | None
    along: CompiledFn | None
    measure: str
    op: str
    threshold: float
    dim: Dim
    rule: str


@dataclass(frozen=True, slots=True)
class CompiledClause:
    """A shape clause compiled to a vectorised function of its leaves."""

    shape: str
    fn: CompiledFn
    leaves: tuple[Leaf, ...]
    rule: str  # file:line
    cond: syntax.Expr
    validations: tuple[CompiledValidation, ...]
    text_: str | None = field(default=None, compare=False, repr=False)

    text = _cached_text("cond")


@dataclass(frozen=True, slots=True)
class Policy:
    """Confidence of a hypothesis: prior, after validation, after refutation."""

    prior: float
    validated: float
    refuted: float


@dataclass(frozen=True, slots=True)
class CompiledAffordance:
    """An affordance compiled: its clauses per shape and confidence."""

    name: str
    parent: str
    clauses: dict[str, CompiledClause]
    confidence: Policy
    rule: str


@dataclass(frozen=True, slots=True)
class RobotProfile:
    """The robot block's quantities, texts and lists."""

    name: str | None
    quantities: dict[str, tuple[float, Dim]]
    texts: dict[str, str]
    lists: dict[str, tuple[tuple[str, str], ...]]


@dataclass(frozen=True)
class RuleSet:
    """A checked, compiled rule set: what `evaluate` runs. Immutable; reload builds a new one."""

    path: str
    files: tuple[str, ...]
    affordances: tuple[CompiledAffordance, ...]
    ontology: Ontology
    robot: RobotProfile
    constants: dict[str, tuple[float, Dim]]
    diagnostics: tuple[Diagnostic, ...] = field(default=())  # warnings left after a clean check

    def affordance(self, name: str) -> CompiledAffordance:
        """The compiled affordance called ``name`` (KeyError if none)."""
        for a in self.affordances:
            if a.name == name:
                return a
        raise KeyError(name)


new_leaf = syntax.maker(Leaf)
new_clause = syntax.maker(CompiledClause)
new_validation = syntax.maker(CompiledValidation)
new_affordance = syntax.maker(CompiledAffordance)
