"""Syntax tree of a rule file: frozen, slotted nodes, each with its source span.

Spans never take part in equality (``field(compare=False)``), so two trees that mean the same
thing compare equal wherever they came from; ``fmt`` relies on this to prove it preserves meaning.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field, fields
from typing import Any, NamedTuple


class Span(NamedTuple):
    """Where a node sits in its file: 1-based lines and columns, end exclusive.

    A named tuple, not a dataclass like the nodes: the parser makes one per node (~30 000 for a
    500-affordance file), and ``tuple.__new__(Span, (...))`` builds one in a third of a slotted
    dataclass's time.
    """

    file: str
    line: int
    col: int
    end_line: int
    end_col: int


_NOSPAN = Span("<none>", 0, 0, 0, 0)


# ---- expressions ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Number:
    """A number literal with its source text and optional unit (``0.5 m``)."""

    value: float
    text: str
    unit: str | None
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Bool:
    """``true`` / ``false``."""

    value: bool
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Name:
    """A bare name: a property, constant or robot quantity."""

    name: str
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Attr:
    """``obj.name``: a property of another shape, an up vector, ..."""

    obj: str
    name: str
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Call:
    """A function call ``func(args...)``."""

    func: str
    args: tuple[Expr, ...]
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Neg:
    """Unary minus."""

    operand: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class BinOp:
    """An arithmetic ``left op right``."""

    op: str  # + - * /
    left: Expr
    right: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Compare:
    """A comparison ``left op right``."""

    op: str  # >= <= > <
    left: Expr
    right: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class InRange:
    """``value in [lo, hi]``."""

    value: Expr
    lo: Expr
    hi: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Direction:
    """``vector aligned|perpendicular direction within tol``."""

    rel: str  # aligned | perpendicular
    vector: Expr
    direction: Expr
    tol: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Not:
    """``not operand``."""

    operand: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Logic:
    """``left and|or right``."""

    op: str  # and | or
    left: Expr
    right: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


Expr = (
    Number | Bool | Name | Attr | Call | Neg | BinOp | Compare | InRange | Direction | Not | Logic
)

# ---- statements ----------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Include:
    """``include "path"``."""

    path: str
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Const:
    """``const NAME = expr``."""

    name: str
    expr: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)
    name_span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Override:
    """``override NAME = expr``: a new value for an included constant."""

    name: str
    expr: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)
    name_span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class RobotItem:
    """One ``name: value`` line of a robot block."""

    name: str
    kind: str  # string | list | expr
    value: str | Expr | tuple[tuple[str, str], ...]
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Robot:
    """A ``robot NAME { ... }`` block."""

    name: str
    items: tuple[RobotItem, ...]
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class ClassAttr:
    """One ``name: value`` attribute of a class declaration."""

    name: str
    value: str | float  # strings keep their text without quotes
    text: str  # source text of the value (quotes included for strings)
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class ClassDecl:
    """``class NAME [: PARENT] [{ attrs }]``: an ontology class."""

    name: str
    parent: str | None
    attrs: tuple[ClassAttr, ...] | None  # None: no body
    span: Span = field(default=_NOSPAN, compare=False, repr=False)
    name_span: Span = field(default=_NOSPAN, compare=False, repr=False)
    parent_span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Clause:
    """``SHAPE: condition``: one shape clause of an affordance."""

    shape: str
    cond: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Validate:
    """A ``validate`` clause: the action that confirms or refutes a hypothesis."""

    strategy: str
    shapes: tuple[str, ...] | None  # None: every shape of the affordance
    action: tuple[str, ...]
    along: Expr | None
    measure: str
    op: str
    threshold: Expr
    span: Span = field(default=_NOSPAN, compare=False, repr=False)
    strategy_span: Span = field(default=_NOSPAN, compare=False, repr=False)
    action_span: Span = field(default=_NOSPAN, compare=False, repr=False)
    measure_span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class ConfItem:
    """One ``key: value`` of a confidence block."""

    key: str
    value: float
    text: str
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Confidence:
    """A ``confidence { ... }`` block (prior, validated, refuted)."""

    items: tuple[ConfItem, ...]
    span: Span = field(default=_NOSPAN, compare=False, repr=False)


@dataclass(frozen=True, slots=True)
class Affordance:
    """``affordance NAME : PARENT { clauses }``."""

    name: str
    parent: str
    items: tuple[Clause | Validate | Confidence, ...]
    span: Span = field(default=_NOSPAN, compare=False, repr=False)
    name_span: Span = field(default=_NOSPAN, compare=False, repr=False)
    parent_span: Span = field(default=_NOSPAN, compare=False, repr=False)
    #: ``override affordance ...``: replaces the affordance of this name an included file defines
    replaces: bool = False


@dataclass(frozen=True, slots=True)
class DropAffordance:
    """``drop affordance NAME``: the affordance an included file defines does not apply here."""

    name: str
    span: Span = field(default=_NOSPAN, compare=False, repr=False)
    name_span: Span = field(default=_NOSPAN, compare=False, repr=False)


Stmt = Include | Const | Override | Robot | ClassDecl | Affordance | DropAffordance | Confidence


@dataclass(frozen=True, slots=True)
class RuleFile:
    """One parsed file: its path and statements in order."""

    path: str
    statements: tuple[Stmt, ...]


def maker(cls: type) -> Callable[..., Any]:
    """A positional constructor of the frozen, slotted node class ``cls`` (every field, in order).

    It gives the same object as ``cls(...)`` but sets the slots through their descriptors; the
    frozen dataclass ``__init__`` (``object.__setattr__`` per field) costs ~1.7 times as much, and
    the parser builds ~30 000 nodes for a 500-affordance file.
    """
    names = [f.name for f in fields(cls)]
    env: dict[str, Any] = {"_new": object.__new__, "_cls": cls}
    env.update({f"_set_{n}": cls.__dict__[n].__set__ for n in names})
    body = "".join(f"    _set_{n}(o, {n})\n" for n in names)
    exec(f"def make({', '.join(names)}):\n    o = _new(_cls)\n{body}    return o\n", env)
    make = env["make"]
    make.__qualname__ = make.__name__ = f"make_{cls.__name__}"
    return make
