"""Load (with includes), check and compile rule files into a `RuleSet`.

One pass gathers every problem (miniwdl style); each expression is typed and, at the same time,
compiled into a numpy closure over per-property columns, so a clean check *is* the compiled form.
"""

from __future__ import annotations

import difflib
import hashlib
import math
import os
import threading
from collections import OrderedDict
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, NamedTuple

import numpy as np

from . import _ast as A
from ._diagnostics import Diagnostic, RuleError, make_diagnostic
from ._format import expr_text
from ._ontology import ClassInfo, Ontology
from ._parser import no_gc, parse_rules
from ._props import DIRECTIONS, FUNCTIONS, PROPS
from ._units import ANGLE, DIMENSIONLESS, FORCE, LENGTH, UNITS, Dim, dim_name, div, mul

Cols = dict[str, Any]
Trace = dict[int, tuple]
Fn = Callable[[Cols, Trace | None], Any]
Ev = Callable[[Any, Cols, Trace | None], Any]  # fn(t, cols, trace) of a compiled `T`

#: Table I validation strategies: action, measure, comparison sense, what it shows
STRATEGIES: dict[str, dict[str, Any]] = {
    "1a": {"actions": {("push",)}, "measure": "resistance", "sense": "resist"},
    "1b": {"actions": {("push",)}, "measure": "resistance", "sense": "give"},
    "2a": {
        "actions": {("grasp", "pull"), ("grasp", "lift")},
        "measure": "resistance",
        "sense": "resist",
    },
    "2b": {
        "actions": {("grasp", "pull"), ("grasp", "lift")},
        "measure": "resistance",
        "sense": "give",
    },
    "3": {"actions": {("push",)}, "measure": "displacement", "sense": "give"},
}
_SENSE_OPS = {"resist": {">=", ">"}, "give": {"<=", "<"}}
_MEASURE_DIM = {"resistance": FORCE, "displacement": LENGTH}
CLASS_ATTRS = {
    "label": str,
    "body_part": str,
    "hands": int,
    "enables": str,
    "validated_by": str,
    "comment": str,
}
CONFIDENCE_KEYS = ("prior", "validated", "refuted")
DEFAULT_CONFIDENCE = {"prior": 0.5, "validated": 0.9, "refuted": 0.1}


# ---- compiled form -------------------------------------------------------------------------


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
    node: A.Expr
    kind: str  # compare | range | direction | bool
    dim: Dim
    negated: bool
    line: int
    op: str = ""
    text_: str | None = field(default=None, compare=False, repr=False)

    text = _cached_text("node")


@dataclass(frozen=True, slots=True)
class CompiledValidation:
    strategy: str
    action: str
    along_text: str | None
    along: Fn | None
    measure: str
    op: str
    threshold: float
    dim: Dim
    rule: str


@dataclass(frozen=True, slots=True)
class CompiledClause:
    shape: str
    fn: Fn
    leaves: tuple[Leaf, ...]
    rule: str  # file:line
    cond: A.Expr
    validations: tuple[CompiledValidation, ...]
    text_: str | None = field(default=None, compare=False, repr=False)

    text = _cached_text("cond")


@dataclass(frozen=True, slots=True)
class Policy:
    prior: float
    validated: float
    refuted: float


@dataclass(frozen=True, slots=True)
class CompiledAffordance:
    name: str
    parent: str
    clauses: dict[str, CompiledClause]
    confidence: Policy
    rule: str


@dataclass(frozen=True, slots=True)
class RobotProfile:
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


_new_leaf = A.maker(Leaf)
_new_clause = A.maker(CompiledClause)
_new_validation = A.maker(CompiledValidation)
_new_affordance = A.maker(CompiledAffordance)


# ---- typed values --------------------------------------------------------------------------


class T(NamedTuple):
    """The type (and compiled form) of one expression.

    The compiled form is data, not a closure: ``fn(t, cols, trace)`` is one of the module's
    ``_ev_*`` functions, shared by every node of its kind, and reads its operands from ``a``,
    ``b``, ``c3`` (child `T` s), ``x`` (a ufunc, a column name, ...) and ``idx`` (the leaf this
    node records in a trace). The checker builds one per node (~11 000 for a 500-affordance
    file): a named tuple built by ``tuple.__new__`` costs a third of a slotted class's
    ``__init__``, and a closure per node (a function and its defaults) cost as much again, and
    twice the objects for the garbage collector to scan.
    """

    kind: str  # qty | bool | vec | err
    dim: Dim = DIMENSIONLESS
    const: Any = None  # python float/bool when known at compile time
    fn: Ev | None = None
    directed: bool = True
    uses_props: bool = False
    a: Any = None
    b: Any = None
    c3: Any = None
    x: Any = None
    idx: int | None = None

    def __repr__(self) -> str:
        return f"T({self.kind!r}, {self.dim!r}, const={self.const!r})"

    @property
    def is_const(self) -> bool:
        return self.const is not None

    def run(self, cols: Cols, trace: Trace | None) -> Any:
        if self.const is not None:
            return self.const
        assert self.fn is not None
        return self.fn(self, cols, trace)


_tuple_new = tuple.__new__  # `_tuple_new(T, (all eleven fields))`: a `T` in the hot paths


def _ev_column(t: T, c: Cols, tr: Trace | None) -> Any:
    return c[t.x]


def _ev_up(t: T, c: Cols, tr: Trace | None) -> Any:
    return t.x * c["up"]


def _ev_flag(t: T, c: Cols, tr: Trace | None) -> Any:
    ok = np.asarray(c[t.x], bool)
    if tr is not None and t.idx is not None:
        tr[t.idx] = (ok, None, ok)
    return ok


def _ev_neg(t: T, c: Cols, tr: Trace | None) -> Any:
    return -t.a.run(c, tr)


def _ev_abs(t: T, c: Cols, tr: Trace | None) -> Any:
    return np.abs(t.a.run(c, tr))


def _ev_angle(t: T, c: Cols, tr: Trace | None) -> Any:
    return _angle(t.a.run(c, tr), t.b.run(c, tr), t.x)


def _ev_reduce(t: T, c: Cols, tr: Trace | None) -> Any:
    args = t.a
    out = args[0].run(c, tr)
    for a in args[1:]:
        out = t.x(out, a.run(c, tr))
    return out


def _ev_binary(t: T, c: Cols, tr: Trace | None) -> Any:
    """Arithmetic (``x`` = np.add, ...) and ``and`` / ``or`` (both sides always run, so every
    leaf is traced for explanations)."""
    return t.x(t.a.run(c, tr), t.b.run(c, tr))


def _ev_not(t: T, c: Cols, tr: Trace | None) -> Any:
    return ~np.asarray(t.a.run(c, tr), dtype=bool)


def _ev_compare(t: T, c: Cols, tr: Trace | None) -> Any:
    x, y = t.a.run(c, tr), t.b.run(c, tr)
    ok = t.x(x, y)
    if tr is not None and t.idx is not None:
        tr[t.idx] = (x, y, ok)
    return ok


def _ev_in_range(t: T, c: Cols, tr: Trace | None) -> Any:
    x, lo, hi = t.a.run(c, tr), t.b.run(c, tr), t.c3.run(c, tr)
    ok = (x >= lo) & (x <= hi)
    if tr is not None and t.idx is not None:
        tr[t.idx] = (x, (lo, hi), ok)
    return ok


def _ev_direction(t: T, c: Cols, tr: Trace | None) -> Any:
    undirected, perpendicular, key = t.x
    ang = _memo(c, key, lambda: _angle(t.a.run(c, tr), t.b.run(c, tr), undirected))
    dev = np.abs(ang - math.pi / 2) if perpendicular else ang
    tol = t.c3.run(c, tr)
    ok = dev <= tol
    if tr is not None and t.idx is not None:
        tr[t.idx] = (dev, tol, ok, ang)
    return ok


ERR = T("err")
_ARITH = {"+": np.add, "-": np.subtract, "*": np.multiply, "/": np.divide}
_CMP = {">=": np.greater_equal, ">": np.greater, "<=": np.less_equal, "<": np.less}


def _kind_name(t: T) -> str:
    if t.kind == "qty":
        return dim_name(t.dim)
    return {"bool": "a condition", "vec": "a direction", "err": "invalid"}[t.kind]


def _did_you_mean(name: str, options) -> str:
    close = difflib.get_close_matches(name, sorted(set(options)), n=1, cutoff=0.6)
    return f"; did you mean `{close[0]}`?" if close else ""


def _angle(a: np.ndarray, b: np.ndarray, undirected: bool) -> np.ndarray:
    """Angle between unit vectors (columns are normalised when built; ``up`` too)."""
    a = np.asarray(a, dtype=float)
    b = np.asarray(b, dtype=float)
    if b.ndim == 1:
        c = a @ b
    elif a.ndim == 1:
        c = b @ a
    else:
        c = np.einsum("ij,ij->i", a, b)
    if undirected:
        c = np.abs(c)
    return np.arccos(np.clip(c, -1.0, 1.0))


def _memo(cols: Cols, key: tuple, compute: Callable[[], Any]) -> Any:
    """Per-evaluation cache: a sub-expression's value depends only on its text and the columns
    (constants are fixed for a rule set), so 50 rules testing `normal aligned up` share one."""
    cache = cols.setdefault("_memo", {})
    if key not in cache:
        cache[key] = compute()
    return cache[key]


# ---- loading -------------------------------------------------------------------------------


@dataclass
class _File:
    display: str
    key: Path
    text: str
    ast: A.RuleFile
    includes: list[Path] = field(default_factory=list)
    closure: set[Path] = field(default_factory=set)  # files it includes, transitively


def _display(path: Path) -> str:
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    # relative inside the working folder (as users type it), absolute outside it
    return rel if not rel.startswith(".." + os.sep) else str(path)


def _read(path: Path, display: str, at: A.Span | None, lines, diags) -> str | None:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        span = at or A.Span(display, 1, 1, 1, 1)
        why = exc.strerror or type(exc).__name__
        diags.append(
            make_diagnostic(
                span, "error", "include-not-found", f"cannot read `{display}`: {why}", lines
            )
        )
        return None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        diags.append(
            Diagnostic(display, 1, 1, "error", "syntax-error", f"not UTF-8 text ({exc.reason})")
        )
        return None


_PARSED: OrderedDict[tuple[str, str], A.RuleFile] = OrderedDict()
_PARSED_MAX = 64
_PARSED_LOCK = threading.Lock()


def _parse_cached(text: str, display: str) -> A.RuleFile:
    """`parse_rules`, remembering the last few trees by (file, sha256 of the text).

    Trees are immutable, so a reload that changes one robot file re-parses only that file.
    """
    key = (display, hashlib.sha256(text.encode("utf-8")).hexdigest())
    with _PARSED_LOCK:
        hit = _PARSED.get(key)
        if hit is not None:
            _PARSED.move_to_end(key)
            return hit
    tree = parse_rules(text, display)
    with _PARSED_LOCK:
        _PARSED[key] = tree
        while len(_PARSED) > _PARSED_MAX:
            _PARSED.popitem(last=False)
    return tree


def _load(root: Path | str, text: str | None, lines, diags) -> list[_File]:
    """Files in post-order (includes before their includer), root last."""
    files: dict[Path, _File] = {}
    order: list[_File] = []
    root = Path(root)
    display = str(root) if text is not None else _display(root)
    _visit(files, order, lines, diags, root, display, text, None, [])
    return order


def _visit(
    files: dict[Path, _File],
    order: list[_File],
    lines,
    diags,
    path: Path,
    display: str,
    text: str | None,
    at: A.Span | None,
    stack: list[Path],
) -> _File | None:
    """`_load` one file and, first, what it includes (a function, not a closure that refers to
    itself: that cycle would keep every loaded tree alive until the cyclic collector runs)."""
    key = path.resolve() if text is None else path
    if key in stack:
        chain = " -> ".join(files[k].display for k in stack[stack.index(key) :] if k in files)
        diags.append(
            make_diagnostic(
                at, "error", "include-cycle", f"include cycle: {chain} -> {display}", lines
            )
        )
        return None
    if key in files:
        return files[key]
    if text is None:
        text = _read(path, display, at, lines, diags)
        if text is None:
            return None
    lines[display] = text.splitlines()
    try:
        ast = _parse_cached(text, display)
    except RuleError as exc:
        diags.extend(exc.diagnostics)
        return None
    f = _File(display, key, text, ast)
    files[key] = f
    for st in ast.statements:
        if isinstance(st, A.Include):
            inc = path.parent / st.path
            sub = _visit(
                files,
                order,
                lines,
                diags,
                inc,
                os.path.normpath(str(Path(display).parent / st.path)),
                None,
                st.span,
                [*stack, key],
            )
            if sub is not None:
                f.includes.append(sub.key)
                f.closure |= {sub.key} | sub.closure
    order.append(f)
    return f


# ---- checking ------------------------------------------------------------------------------


@dataclass
class _ConstDef:
    node: A.Const
    file: _File
    override: A.Override | None = None
    override_file: _File | None = None
    used: bool = False
    value: T | None = None
    busy: bool = False


class _Checker:
    def __init__(self, files: list[_File], lines, diags: list[Diagnostic]) -> None:
        self.files = files
        self.lines = lines
        self.diags = diags
        self.consts: dict[str, _ConstDef] = {}
        self.robot: A.Robot | None = None
        self.robot_file: _File | None = None
        self.robot_values: dict[str, T] = {}
        self.robot_busy: set[str] = set()
        self.classes: dict[str, tuple[A.ClassDecl, _File]] = {}
        self.affordances: list[tuple[A.Affordance, _File]] = []
        self._aff_by_name: dict[str, A.Affordance] = {}
        self.confidence: tuple[A.Confidence, _File] | None = None
        self.leaves: list[Leaf] | None = None
        self.negated = False
        # memoised types: a property or direction read, a literal, a validation threshold
        self._name_t: dict[str, T] = {}
        self._number_t: dict[tuple[float, str | None], T] = {}
        self._threshold_t: dict[int, T] = {}
        self._dims: dict[tuple[str, Dim, Dim], Dim] = {}
        self._prop_t: dict[tuple[str, str], T] = {}
        self._validation_cv: dict[int, CompiledValidation] = {}
        self._default_policy: Policy | None = None
        self._robot_items: dict[str, A.RobotItem] | None = None

    # diagnostics
    def err(self, span: A.Span, code: str, msg: str) -> None:
        self.diags.append(make_diagnostic(span, "error", code, msg, self.lines))

    def warn(self, span: A.Span, code: str, msg: str) -> None:
        self.diags.append(make_diagnostic(span, "warning", code, msg, self.lines))

    @staticmethod
    def _where(span: A.Span) -> str:
        return f"{span.file}:{span.line}"

    # gathering
    def gather(self) -> None:
        overrides: list[tuple[A.Override, _File]] = []
        for f in self.files:
            robots_here = 0
            conf_here = 0
            for st in f.ast.statements:
                if isinstance(st, A.Const):
                    prev = self.consts.get(st.name)
                    if prev is not None:
                        self.err(
                            st.name_span,
                            "duplicate-definition",
                            f"constant `{st.name}` is already defined at "
                            f"{self._where(prev.node.span)}; use `override {st.name} = ...` "
                            "in the including file to change it",
                        )
                    else:
                        self.consts[st.name] = _ConstDef(st, f)
                elif isinstance(st, A.Override):
                    overrides.append((st, f))
                elif isinstance(st, A.Robot):
                    robots_here += 1
                    if robots_here > 1:
                        self.err(
                            st.span,
                            "duplicate-definition",
                            f"second robot block in {f.display}; a file has one robot",
                        )
                    elif (
                        self.robot is not None
                        and self.robot_file is not None
                        and (self.robot_file.key not in f.closure)
                    ):
                        self.err(
                            st.span,
                            "duplicate-definition",
                            f"robot `{st.name}` conflicts with robot `{self.robot.name}` "
                            f"at {self._where(self.robot.span)} (neither file includes "
                            "the other)",
                        )
                    else:
                        self.robot, self.robot_file = st, f
                elif isinstance(st, A.Confidence):
                    conf_here += 1
                    if conf_here > 1 or (
                        self.confidence is not None
                        and self.confidence[1].key not in f.closure
                        and self.confidence[1] is not f
                    ):
                        self.err(
                            st.span,
                            "duplicate-definition",
                            "default confidence policy defined twice",
                        )
                    else:
                        self.confidence = (st, f)
                elif isinstance(st, A.ClassDecl):
                    if st.name in self.classes:
                        prev = self.classes[st.name][0]
                        self.err(
                            st.name_span,
                            "duplicate-definition",
                            f"class `{st.name}` is already defined at {self._where(prev.span)}",
                        )
                    else:
                        self.classes[st.name] = (st, f)
                elif isinstance(st, A.Affordance):
                    dup = self._aff_by_name.get(st.name)
                    if dup is not None:
                        self.err(
                            st.name_span,
                            "duplicate-definition",
                            f"affordance `{st.name}` is already defined at {self._where(dup.span)}",
                        )
                    else:
                        self.affordances.append((st, f))
                        self._aff_by_name[st.name] = st
        for ov, f in overrides:
            d = self.consts.get(ov.name)
            if d is None:
                self.err(
                    ov.name_span,
                    "bad-override",
                    f"`override {ov.name}`: no included file defines constant `{ov.name}`"
                    + _did_you_mean(ov.name, self.consts),
                )
            elif d.file is f or d.file.key not in f.closure:
                self.err(
                    ov.name_span,
                    "bad-override",
                    f"`override {ov.name}` must be in a file that includes "
                    f"{d.file.display}, where it is defined; edit the constant instead",
                )
            elif d.override is not None and (
                d.override_file is f or d.override_file.key not in f.closure  # type: ignore[union-attr]
            ):
                self.err(
                    ov.name_span,
                    "duplicate-definition",
                    f"`{ov.name}` is already overridden at {self._where(d.override.span)}",
                )
            else:
                d.override, d.override_file = ov, f

    # constants and robot fields
    def const_value(self, name: str, span: A.Span) -> T:
        d = self.consts[name]
        d.used = True
        if d.value is not None:
            return d.value
        if d.busy:
            self.err(span, "cyclic-definition", f"constant `{name}` is defined in terms of itself")
            return ERR
        d.busy = True
        base = self.typed(d.node.expr, None, f"constant `{name}`")
        value = base
        if d.override is not None:
            value = self.typed(d.override.expr, None, f"override of `{name}`")
            if base.kind == "qty" and value.kind == "qty" and base.dim != value.dim:
                self.err(
                    d.override.expr.span,
                    "unit-mismatch",
                    f"override of `{name}` is {_kind_name(value)} but the constant is "
                    f"{_kind_name(base)} ({self._where(d.node.span)})",
                )
                value = ERR
        if value.kind not in ("qty", "bool", "err"):
            self.err(
                d.node.expr.span,
                "type-mismatch",
                f"constant `{name}` must be a quantity or a condition, not {_kind_name(value)}",
            )
            value = ERR
        d.busy = False
        d.value = value
        return value

    def robot_value(self, node: A.Attr) -> T:
        if self.robot is None:
            self.err(
                node.span,
                "unknown-name",
                f"`robot.{node.name}` is used but no robot block is defined "
                "(add `robot NAME { ... }` or include a robot file)",
            )
            return ERR
        if self._robot_items is None:  # first robot field read: index the block once
            self._robot_items = {it.name: it for it in self.robot.items}
        items = self._robot_items
        it = items.get(node.name)
        if it is None:
            self.err(
                node.span,
                "unknown-name",
                f"robot `{self.robot.name}` has no field `{node.name}`"
                + _did_you_mean(node.name, items),
            )
            return ERR
        if it.kind != "expr":
            self.err(
                node.span, "type-mismatch", f"robot field `{node.name}` is text, not a quantity"
            )
            return ERR
        if node.name in self.robot_values:
            return self.robot_values[node.name]
        if node.name in self.robot_busy:
            self.err(
                node.span,
                "cyclic-definition",
                f"robot field `{node.name}` is defined in terms of itself",
            )
            return ERR
        self.robot_busy.add(node.name)
        v = self.typed(it.value, None, f"robot field `{node.name}`")  # type: ignore[arg-type]
        self.robot_busy.discard(node.name)
        self.robot_values[node.name] = v
        return v

    # expressions
    def typed(self, e: A.Expr, shape: str | None, ctx: str) -> T:
        return _DISPATCH[type(e)](self, e, shape, ctx)

    def _number(self, e: A.Number, shape: str | None, ctx: str) -> T:
        key = (e.value, e.unit)
        t = self._number_t.get(key)
        if t is None:
            if e.unit is None:
                t = T("qty", DIMENSIONLESS, e.value)
            else:
                factor, dim = UNITS[e.unit]
                t = T("qty", dim, e.value * factor)
            self._number_t[key] = t
        return t

    def _bool(self, e: A.Bool, shape: str | None, ctx: str) -> T:
        return T("bool", const=e.value)

    def _attr(self, e: A.Attr, shape: str | None, ctx: str) -> T:
        if e.obj != "robot":
            self.err(e.span, "unknown-name", f"`{e.obj}.{e.name}`: only `robot.FIELD` has fields")
            return ERR
        return self.robot_value(e)

    def _neg(self, e: A.Neg, shape: str | None, ctx: str) -> T:
        t = self.typed(e.operand, shape, ctx)
        if t.kind == "err":
            return ERR
        if t.kind == "bool":
            self.err(
                e.span,
                "type-mismatch",
                "`-` needs a quantity or a direction; use `not` to negate a condition",
            )
            return ERR
        if t.is_const:
            return T(t.kind, t.dim, -t.const)
        return T(t.kind, t.dim, fn=_ev_neg, directed=t.directed, uses_props=t.uses_props, a=t)

    def _name(self, e: A.Name, shape: str | None, ctx: str) -> T:
        d = self.consts.get(e.name)
        if d is not None:
            if d.value is not None:  # `const_value` of a constant already typed
                d.used = True
                return d.value
            return self.const_value(e.name, e.span)
        t = self._prop_t.get((e.name, shape))  # a property already read in this shape
        if t is not None:
            return t
        prop = PROPS.get(e.name)
        if prop is not None:
            if shape is None:
                self.err(
                    e.span,
                    "not-constant",
                    f"{ctx} cannot use `{e.name}`: it is a property of each primitive",
                )
                return ERR
            if shape not in prop.shapes:
                have = ", ".join(n for n, p in PROPS.items() if shape in p.shapes)
                self.err(
                    e.span,
                    "wrong-shape",
                    f"`{e.name}` is not a property of a {shape} ({shape} has: {have})",
                )
                return ERR
            name = e.name
            if prop.kind == "bool" and self.leaves is not None:
                idx = self._record(e, "bool", DIMENSIONLESS)
                return T("bool", fn=_ev_flag, uses_props=True, x=name, idx=idx)
            t = self._name_t.get(name)
            if t is None:
                t = self._name_t[name] = T(
                    prop.kind,
                    prop.dim,
                    fn=_ev_column,
                    directed=prop.directed,
                    uses_props=True,
                    x=name,
                )
            if prop.kind != "bool":  # a condition is recorded as a leaf wherever it is read
                self._prop_t[(name, shape)] = t
            return t
        if e.name in DIRECTIONS:
            t = self._name_t.get(e.name)
            if t is None:
                sign = 1.0 if e.name == "up" else -1.0
                t = self._name_t[e.name] = T("vec", fn=_ev_up, x=sign)
            return t
        options = [*self.consts, *DIRECTIONS]
        if shape is not None:
            options += [n for n, p in PROPS.items() if shape in p.shapes]
        if e.name == "robot":
            self.err(e.span, "unknown-name", "`robot` alone is not a value; use `robot.FIELD`")
        else:
            self.err(
                e.span, "unknown-name", f"unknown name `{e.name}`" + _did_you_mean(e.name, options)
            )
        return ERR

    def _call(self, e: A.Call, shape: str | None, ctx: str) -> T:
        if e.func not in FUNCTIONS:
            self.err(
                e.span,
                "unknown-name",
                f"unknown function `{e.func}` (functions: {', '.join(FUNCTIONS)})"
                + _did_you_mean(e.func, FUNCTIONS),
            )
            return ERR
        args = [self.typed(a, shape, ctx) for a in e.args]
        if any(a.kind == "err" for a in args):
            return ERR
        want = {"min": None, "max": None, "abs": 1, "angle": 2}[e.func]
        if (want is not None and len(args) != want) or (want is None and len(args) < 2):
            n = "at least 2" if want is None else str(want)
            self.err(e.span, "type-mismatch", f"`{e.func}` takes {n} arguments, got {len(args)}")
            return ERR
        uses = any(a.uses_props for a in args)
        if e.func == "angle":
            if any(a.kind != "vec" for a in args):
                self.err(e.span, "type-mismatch", "`angle` takes two directions")
                return ERR
            a, b = args
            und = not (a.directed and b.directed)
            return T(
                "qty",
                ANGLE,
                fn=_ev_angle,
                uses_props=uses,
                a=a,
                b=b,
                x=und,
            )
        if any(a.kind != "qty" for a in args):
            self.err(e.span, "type-mismatch", f"`{e.func}` takes quantities")
            return ERR
        dims = {a.dim for a in args}
        if len(dims) > 1:
            self.err(
                e.span,
                "unit-mismatch",
                f"`{e.func}` mixes " + " and ".join(sorted(dim_name(d) for d in dims)),
            )
            return ERR
        dim = args[0].dim
        if e.func == "abs":
            a = args[0]
            if a.is_const:
                return T("qty", dim, abs(a.const))
            return T("qty", dim, fn=_ev_abs, uses_props=uses, a=a)
        red = np.minimum if e.func == "min" else np.maximum
        if all(a.is_const for a in args):
            return T("qty", dim, float((min if e.func == "min" else max)(a.const for a in args)))

        return T("qty", dim, fn=_ev_reduce, uses_props=uses, a=tuple(args), x=red)

    def _binop(self, e: A.BinOp, shape: str | None, ctx: str) -> T:
        a = _DISPATCH[type(e.left)](self, e.left, shape, ctx)
        b = _DISPATCH[type(e.right)](self, e.right, shape, ctx)
        if a.kind != "qty" or b.kind != "qty":
            if a.kind == "err" or b.kind == "err":
                return ERR
            bad = e.left if a.kind != "qty" else e.right
            self.err(
                bad.span,
                "type-mismatch",
                f"`{e.op}` needs quantities; `{expr_text(bad)}` is "
                f"{_kind_name(a if a.kind != 'qty' else b)}",
            )
            return ERR
        op = e.op
        if op == "+" or op == "-":
            if a.dim != b.dim:
                self.err(
                    e.span,
                    "unit-mismatch",
                    f"cannot {'add' if op == '+' else 'subtract'} {dim_name(b.dim)} "
                    f"{'to' if op == '+' else 'from'} {dim_name(a.dim)}: "
                    f"`{expr_text(e.left)}` is {dim_name(a.dim)} but `{expr_text(e.right)}` "
                    f"is {dim_name(b.dim)}",
                )
                return ERR
            dim = a.dim
        else:  # dimensions of products and quotients, worked out once per pair
            key = (op, a.dim, b.dim)
            dim = self._dims.get(key)
            if dim is None:
                dim = self._dims[key] = (mul if op == "*" else div)(a.dim, b.dim)
        x, y = a.const, b.const
        if x is not None and y is not None:
            if op == "/" and y == 0:
                self.err(e.span, "invalid-value", f"division by zero in {ctx}")
                return ERR
            v = x + y if op == "+" else x - y if op == "-" else x * y if op == "*" else x / y
            return _tuple_new(
                T, ("qty", dim, float(v), None, True, False, None, None, None, None, None)
            )
        return _tuple_new(
            T, ("qty", dim, None, _ev_binary, True, True, a, b, None, _ARITH[op], None)
        )

    def _logic(self, e: A.Logic | A.Not, shape: str | None, ctx: str) -> T:
        if type(e) is A.Not:
            self.negated = not self.negated
            t = _DISPATCH[type(e.operand)](self, e.operand, shape, ctx)
            self.negated = not self.negated
            if t.kind == "err":
                return ERR
            if t.kind != "bool":
                self.err(
                    e.operand.span,
                    "type-mismatch",
                    f"`not` needs a condition; `{expr_text(e.operand)}` is {_kind_name(t)}",
                )
                return ERR
            if t.const is not None:
                return T("bool", DIMENSIONLESS, not t.const, None, True, False)
            return _tuple_new(
                T, ("bool", DIMENSIONLESS, None, _ev_not, True, True, t, None, None, None, None)
            )
        a = _DISPATCH[type(e.left)](self, e.left, shape, ctx)
        b = _DISPATCH[type(e.right)](self, e.right, shape, ctx)
        if a.kind != "bool" or b.kind != "bool":
            for t, side in ((a, e.left), (b, e.right)):
                if t.kind not in ("bool", "err"):
                    self.err(
                        side.span,
                        "type-mismatch",
                        f"`{e.op}` needs conditions on both sides; `{expr_text(side)}` is "
                        f"{_kind_name(t)}",
                    )
                    return ERR
            return ERR  # one side is invalid
        f = np.logical_and if e.op == "and" else np.logical_or
        return _tuple_new(
            T, ("bool", DIMENSIONLESS, None, _ev_binary, True, True, a, b, None, f, None)
        )

    def _record(self, e, kind: str, dim: Dim, op: str = "") -> int | None:
        leaves = self.leaves
        if leaves is None:
            return None
        idx = len(leaves)
        leaves.append(_new_leaf(idx, e, kind, dim, self.negated, e.span.line, op, None))
        return idx

    def _leaf(self, e, shape: str | None, ctx: str) -> T:
        kind = type(e)
        if kind is A.Compare:
            a = _DISPATCH[type(e.left)](self, e.left, shape, ctx)
            b = _DISPATCH[type(e.right)](self, e.right, shape, ctx)
            if a.kind != "qty" or b.kind != "qty":
                if a.kind == "err" or b.kind == "err":
                    return ERR
                for t, side in ((a, e.left), (b, e.right)):
                    if t.kind != "qty":
                        self.err(
                            side.span,
                            "type-mismatch",
                            f"`{e.op}` compares quantities; `{expr_text(side)}` is {_kind_name(t)}",
                        )
                        return ERR
            if a.dim != b.dim:
                self.err(
                    e.right.span,
                    "unit-mismatch",
                    f"`{expr_text(e.left)}` is {dim_name(a.dim)} but `{expr_text(e.right)}` "
                    f"is {dim_name(b.dim)}",
                )
                return ERR
            leaves = self.leaves  # `_record`, inline
            idx = None
            if leaves is not None:
                idx = len(leaves)
                leaves.append(
                    _new_leaf(idx, e, "compare", a.dim, self.negated, e.span.line, e.op, None)
                )
            return _tuple_new(
                T,
                ("bool", DIMENSIONLESS, None, _ev_compare, True, True, a, b, None, _CMP[e.op], idx),
            )
        if kind is A.InRange:
            v = _DISPATCH[type(e.value)](self, e.value, shape, ctx)
            lo = _DISPATCH[type(e.lo)](self, e.lo, shape, ctx)
            hi = _DISPATCH[type(e.hi)](self, e.hi, shape, ctx)
            if v.kind != "qty" or lo.kind != "qty" or hi.kind != "qty":
                if v.kind == "err" or lo.kind == "err" or hi.kind == "err":
                    return ERR
                for t, side in ((v, e.value), (lo, e.lo), (hi, e.hi)):
                    if t.kind != "qty":
                        self.err(
                            side.span,
                            "type-mismatch",
                            f"`in [..]` needs quantities; `{expr_text(side)}` is {_kind_name(t)}",
                        )
                        return ERR
            if lo.dim != v.dim or hi.dim != v.dim:
                for t, side in ((lo, e.lo), (hi, e.hi)):
                    if t.dim != v.dim:
                        self.err(
                            side.span,
                            "unit-mismatch",
                            f"`{expr_text(e.value)}` is {dim_name(v.dim)} but "
                            f"`{expr_text(side)}` is {dim_name(t.dim)}",
                        )
                        return ERR
            if lo.const is not None and hi.const is not None and lo.const > hi.const:
                self.err(
                    e.span,
                    "empty-range",
                    f"empty range: `{expr_text(e.lo)}` is more than `{expr_text(e.hi)}`",
                )
                return ERR
            idx = self._record(e, "range", v.dim)
            return _tuple_new(
                T, ("bool", DIMENSIONLESS, None, _ev_in_range, True, True, v, lo, hi, None, idx)
            )
        # Direction
        vec = _DISPATCH[type(e.vector)](self, e.vector, shape, ctx)
        d = _DISPATCH[type(e.direction)](self, e.direction, shape, ctx)
        tol = _DISPATCH[type(e.tol)](self, e.tol, shape, ctx)
        if vec.kind == "err" or d.kind == "err" or tol.kind == "err":
            return ERR
        if vec.kind != "vec" or d.kind != "vec":
            for t, side in ((vec, e.vector), (d, e.direction)):
                if t.kind != "vec":
                    self.err(
                        side.span,
                        "type-mismatch",
                        f"`{e.rel}` relates two directions; `{expr_text(side)}` is {_kind_name(t)}",
                    )
                    return ERR
        if tol.kind != "qty" or tol.dim != ANGLE:
            self.err(
                e.tol.span,
                "unit-mismatch",
                f"the tolerance after `within` must be an angle (deg or rad); "
                f"`{expr_text(e.tol)}` is {_kind_name(tol)}",
            )
            return ERR
        und = not (vec.directed and d.directed)
        perp = e.rel == "perpendicular"
        idx = self._record(e, "direction", ANGLE, e.rel)

        key = ("angle", e.vector, e.direction, und)
        return _tuple_new(
            T,
            (
                "bool",
                DIMENSIONLESS,
                None,
                _ev_direction,
                True,
                True,
                vec,
                d,
                tol,
                (und, perp, key),
                idx,
            ),
        )

    # top-level pieces
    def check_ontology(self) -> Ontology:
        infos: dict[str, ClassInfo] = {}
        for name, (decl, _f) in self.classes.items():
            attrs: dict[str, Any] = {}
            for at in decl.attrs or ():
                if at.name in attrs:
                    self.err(
                        at.span,
                        "duplicate-definition",
                        f"attribute `{at.name}` of class `{name}` given twice",
                    )
                    continue
                want = CLASS_ATTRS.get(at.name)
                if want is None:
                    self.err(
                        at.span,
                        "unknown-name",
                        f"unknown class attribute `{at.name}` (attributes: "
                        f"{', '.join(CLASS_ATTRS)})" + _did_you_mean(at.name, CLASS_ATTRS),
                    )
                    continue
                if want is str and not isinstance(at.value, str):
                    self.err(
                        at.span,
                        "type-mismatch",
                        f"class attribute `{at.name}` is text; "
                        f'write it in quotes: {at.name} = "..."',
                    )
                    continue
                if want is int and (
                    isinstance(at.value, str) or at.value != int(at.value) or at.value < 0
                ):
                    self.err(
                        at.span,
                        "type-mismatch",
                        f"class attribute `{at.name}` is a whole number >= 0",
                    )
                    continue
                value = int(at.value) if want is int else at.value
                if at.name == "validated_by":
                    strategies = tuple(s.strip() for s in str(value).split(",") if s.strip())
                    bad = [s for s in strategies if s not in STRATEGIES]
                    if bad:
                        self.err(
                            at.span,
                            "unknown-name",
                            f"unknown validation strategy `{bad[0]}` (strategies: "
                            f"{', '.join(STRATEGIES)})",
                        )
                        continue
                    value = strategies
                attrs[at.name] = value
            infos[name] = ClassInfo(name, decl.parent, attrs, f"{decl.span.file}:{decl.span.line}")
        for name, (decl, _f) in self.classes.items():
            if decl.parent is not None and decl.parent not in self.classes:
                self.err(
                    decl.parent_span,
                    "unknown-name",
                    f"class `{name}`: unknown parent class `{decl.parent}`"
                    + _did_you_mean(decl.parent, self.classes),
                )
                infos[name] = ClassInfo(name, None, infos[name].attrs, infos[name].source)
        # cycles
        for name in list(infos):
            seen, cur = [], name
            while cur is not None and cur in infos:
                if cur in seen:
                    decl = self.classes[name][0]
                    if name == seen[0]:
                        self.err(
                            decl.name_span,
                            "cyclic-definition",
                            f"class `{name}` is its own ancestor: " + " -> ".join([*seen, cur]),
                        )
                    infos[name] = ClassInfo(name, None, infos[name].attrs, infos[name].source)
                    break
                seen.append(cur)
                cur = infos[cur].parent
        aff_names = {a.name for a, _ in self.affordances}
        for aff, _f in self.affordances:
            decl = self.classes.get(aff.name)
            if aff.parent not in self.classes and aff.parent not in aff_names:
                hint = _did_you_mean(aff.parent, self.classes)
                if not self.classes:
                    hint += ' (no classes are defined: include "ontology.aff"?)'
                self.err(
                    aff.parent_span,
                    "unknown-name",
                    f"affordance `{aff.name}`: unknown class `{aff.parent}`" + hint,
                )
            if decl is not None and decl[0].parent != aff.parent:
                self.err(
                    aff.parent_span,
                    "parent-mismatch",
                    f"affordance `{aff.name}` is declared `is {aff.parent}` but class "
                    f"`{aff.name}` has parent `{decl[0].parent}` at "
                    f"{self._where(decl[0].span)}",
                )
            shapes = tuple(it.shape for it in aff.items if isinstance(it, A.Clause))
            base = infos.get(aff.name)
            attrs = dict(base.attrs) if base else {}
            infos[aff.name] = ClassInfo(
                aff.name, aff.parent, attrs, f"{aff.span.file}:{aff.span.line}", shapes, True
            )
        return Ontology(infos)

    def policy(self, items: list[A.Confidence], where: A.Span) -> Policy:
        values = dict(DEFAULT_CONFIDENCE)
        for conf in items:
            seen: set[str] = set()
            for it in conf.items:
                if it.key not in CONFIDENCE_KEYS:
                    self.err(
                        it.span,
                        "unknown-name",
                        f"unknown confidence key `{it.key}` (keys: prior, validated, refuted)"
                        + _did_you_mean(it.key, CONFIDENCE_KEYS),
                    )
                    continue
                if it.key in seen:
                    self.err(it.span, "duplicate-definition", f"`{it.key}` given twice")
                    continue
                seen.add(it.key)
                if not 0.0 <= it.value <= 1.0:
                    self.err(it.span, "bad-confidence", f"`{it.key} = {it.text}` is outside [0, 1]")
                    continue
                values[it.key] = it.value
        p = Policy(values["prior"], values["validated"], values["refuted"])
        if not p.refuted < p.prior < p.validated:
            self.err(
                where,
                "bad-confidence",
                f"confidence policy needs refuted < prior < validated; got refuted = "
                f"{p.refuted:g}, prior = {p.prior:g}, validated = {p.validated:g}",
            )
        return p

    def validation(
        self, v: A.Validate, aff: A.Affordance, shape: str, onto: Ontology, report: bool
    ) -> CompiledValidation | None:
        """`_validation`; without `along` the result is the same for every shape: built once."""
        if v.along is None and not report:
            cv = self._validation_cv.get(id(v))
            if cv is not None:
                return cv
        cv = self._validation(v, aff, shape, onto, report)
        if v.along is None and cv is not None:
            self._validation_cv[id(v)] = cv
        return cv

    def _validation(
        self, v: A.Validate, aff: A.Affordance, shape: str, onto: Ontology, report: bool
    ) -> CompiledValidation | None:
        spec = STRATEGIES.get(v.strategy)
        if spec is None:
            if report:
                self.err(
                    v.strategy_span,
                    "unknown-name",
                    f"unknown validation strategy `{v.strategy}` (strategies: "
                    f"{', '.join(STRATEGIES)})",
                )
            return None
        ok = True
        if report:
            if v.action not in spec["actions"]:
                wants = " or ".join(sorted("`" + " and ".join(a) + "`" for a in spec["actions"]))
                self.err(
                    v.action_span,
                    "strategy-mismatch",
                    f"strategy {v.strategy} is {wants}, not `{' and '.join(v.action)}`",
                )
                ok = False
            if v.measure != spec["measure"]:
                if v.measure in _MEASURE_DIM:
                    self.err(
                        v.measure_span,
                        "strategy-mismatch",
                        f"strategy {v.strategy} measures {spec['measure']}, not {v.measure}",
                    )
                else:
                    self.err(
                        v.measure_span,
                        "unknown-name",
                        f"unknown measure `{v.measure}` (measures: resistance, "
                        "displacement)" + _did_you_mean(v.measure, _MEASURE_DIM),
                    )
                ok = False
            sense = spec["sense"]
            if spec["measure"] == "resistance" and v.op not in _SENSE_OPS[sense]:
                want = ">=" if sense == "resist" else "<="
                what = (
                    "must resist (resistance >= ϑ)"
                    if sense == "resist"
                    else "must give way (resistance <= ϑ)"
                )
                self.err(
                    v.span,
                    "strategy-mismatch",
                    f"strategy {v.strategy}: the object {what}; use `{want}`, not `{v.op}`",
                )
                ok = False
            if spec["measure"] == "displacement" and v.op not in (">=", ">"):
                self.err(
                    v.span,
                    "strategy-mismatch",
                    f"strategy 3 checks the object moved: use `displacement >= ...`, not `{v.op}`",
                )
                ok = False
            allowed = onto.validated_by(aff.name)
            if allowed and v.strategy not in allowed:
                owner = onto.validated_by_owner(aff.name)
                kind = (
                    "resist"
                    if all(STRATEGIES[s]["sense"] == "resist" for s in allowed)
                    else "give way"
                )
                does = "tests that it gives way" if sense == "give" else "tests that it resists"
                self.err(
                    v.strategy_span,
                    "strategy-mismatch",
                    f"`{aff.name}` is a {owner} affordance, validated by "
                    f"{' or '.join(allowed)} (it must {kind}); {v.strategy} {does}",
                )
                ok = False
        thr = self._threshold_t.get(id(v))
        if thr is None:  # the same for every shape of the affordance
            thr = self._threshold_t[id(v)] = self.typed(v.threshold, None, "a validation threshold")
        if thr.kind == "err":
            return None
        want_dim = _MEASURE_DIM.get(spec["measure"], FORCE)
        if thr.kind != "qty" or thr.dim != want_dim:
            if report:
                self.err(
                    v.threshold.span,
                    "unit-mismatch",
                    f"{spec['measure']} is {dim_name(want_dim)} but "
                    f"`{expr_text(v.threshold)}` is {_kind_name(thr)}",
                )
            return None
        along = None
        if v.along is not None:
            t = self.typed(v.along, shape, f"`along` of the {shape} clause")
            if t.kind == "err":
                return None
            if t.kind != "vec":
                if report:
                    self.err(
                        v.along.span,
                        "type-mismatch",
                        f"`along` takes a direction; `{expr_text(v.along)}` is {_kind_name(t)}",
                    )
                return None
            along = t.run
        if not ok:
            return None
        return _new_validation(
            v.strategy,
            " and ".join(v.action),
            None if v.along is None else expr_text(v.along),
            along,
            v.measure,
            v.op,
            float(thr.const),
            thr.dim,
            f"{v.span.file}:{v.span.line}",
        )

    def compile_affordances(self, onto: Ontology, default_conf: list[A.Confidence]):
        out = []
        for aff, _f in self.affordances:
            clauses: dict[str, CompiledClause] = {}
            confs: list[A.Confidence] = []
            validates: list[A.Validate] = []
            clause_items: list[A.Clause] = []
            for it in aff.items:
                kind = type(it)
                if kind is A.Clause:
                    clause_items.append(it)  # type: ignore[arg-type]
                elif kind is A.Validate:
                    validates.append(it)  # type: ignore[arg-type]
                else:
                    confs.append(it)  # type: ignore[arg-type]
            clause_shapes = [it.shape for it in clause_items]
            if len(confs) > 1:
                self.err(
                    confs[1].span,
                    "duplicate-definition",
                    f"affordance `{aff.name}` has two confidence lines",
                )
            if confs:
                policy = self.policy([*default_conf, confs[0]], confs[0].span)
            elif self._default_policy is not None:  # the file's default, already checked
                policy = self._default_policy
            else:
                n_diags = len(self.diags)
                policy = self.policy(default_conf, aff.name_span)
                if len(self.diags) == n_diags:  # a faulty default is reported at each affordance
                    self._default_policy = policy
            for v in validates:
                for s in v.shapes or ():
                    if s not in clause_shapes:
                        self.err(
                            v.span,
                            "wrong-shape",
                            f"`validate ... on {s}` but `{aff.name}` has no {s} clause",
                        )
            reported: set[int] = set()
            for it in clause_items:
                if it.shape in clauses:
                    self.err(
                        it.span,
                        "duplicate-definition",
                        f"affordance `{aff.name}` has two {it.shape} clauses; join them with `or`",
                    )
                    continue
                self.leaves = []
                self.negated = False
                t = _DISPATCH[type(it.cond)](
                    self, it.cond, it.shape, f"the {it.shape} clause of `{aff.name}`"
                )
                leaves = tuple(self.leaves)
                self.leaves = None
                if t.kind not in ("bool", "err"):
                    self.err(
                        it.cond.span,
                        "type-mismatch",
                        f"a clause needs a condition; `{expr_text(it.cond)}` is {_kind_name(t)}",
                    )
                    t = ERR
                vals = []
                for v in validates:
                    if v.shapes is not None and it.shape not in v.shapes:
                        continue
                    cv = self.validation(v, aff, it.shape, onto, report=id(v) not in reported)
                    reported.add(id(v))
                    if cv is not None:
                        vals.append(cv)
                if not any(v.shapes is None or it.shape in v.shapes for v in validates):
                    self.warn(
                        it.span,
                        "missing-validation",
                        f"the {it.shape} clause of `{aff.name}` has no `validate` line",
                    )
                if t.kind == "err":
                    continue
                if t.is_const:
                    value = bool(t.const)
                    fn = lambda c, tr, value=value: np.full(c["n"], value)  # noqa: E731
                else:
                    fn = t.run
                clauses[it.shape] = _new_clause(
                    it.shape,
                    fn,
                    leaves,
                    f"{it.span.file}:{it.span.line}",
                    it.cond,
                    tuple(vals),
                    None,
                )
            for v in validates:  # validate lines of an affordance without clauses
                if id(v) not in reported:
                    self.validation(v, aff, "plane", onto, report=True)
            out.append(
                _new_affordance(
                    aff.name, aff.parent, clauses, policy, f"{aff.span.file}:{aff.span.line}"
                )
            )
        return tuple(out)

    def run(self, root_display: str) -> RuleSet:
        self.gather()
        onto = self.check_ontology()
        default_conf = [self.confidence[0]] if self.confidence else []
        affordances = self.compile_affordances(onto, default_conf)
        if default_conf and not affordances:
            self.policy(default_conf, default_conf[0].span)
        consts: dict[str, tuple[float, Dim]] = {}
        for name, d in self.consts.items():
            was_used = d.used
            t = self.const_value(name, d.node.name_span)
            d.used = was_used
            if t.kind == "qty":
                consts[name] = (float(t.const), t.dim)
        for name, d in self.consts.items():
            if not d.used:
                self.warn(d.node.name_span, "unused-const", f"constant `{name}` is never used")
        robot_q: dict[str, tuple[float, Dim]] = {}
        texts: dict[str, str] = {}
        lists: dict[str, tuple[tuple[str, str], ...]] = {}
        if self.robot is not None:
            seen: set[str] = set()
            for it in self.robot.items:
                if it.name in seen:
                    self.err(
                        it.span, "duplicate-definition", f"robot field `{it.name}` given twice"
                    )
                    continue
                seen.add(it.name)
                if it.kind == "string":
                    texts[it.name] = it.value  # type: ignore[assignment]
                elif it.kind == "list":
                    lists[it.name] = it.value  # type: ignore[assignment]
                else:
                    t = self.robot_value(A.Attr("robot", it.name, it.span))
                    if t.kind == "qty":
                        robot_q[it.name] = (float(t.const), t.dim)
        robot = RobotProfile(self.robot.name if self.robot else None, robot_q, texts, lists)
        return RuleSet(
            root_display,
            tuple(f.display for f in self.files),
            affordances,
            onto,
            robot,
            consts,
        )


_DISPATCH = {
    A.Number: _Checker._number,
    A.Bool: _Checker._bool,
    A.Name: _Checker._name,
    A.Attr: _Checker._attr,
    A.Call: _Checker._call,
    A.Neg: _Checker._neg,
    A.BinOp: _Checker._binop,
    A.Logic: _Checker._logic,
    A.Not: _Checker._logic,
    A.Compare: _Checker._leaf,
    A.InRange: _Checker._leaf,
    A.Direction: _Checker._leaf,
}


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
    root = Path(name) if text is not None else Path(path)  # type: ignore[arg-type]
    files = _load(root, text, lines, diags)
    if not files or any(d.severity == "error" for d in diags):
        return None, _sort(diags)
    checker = _Checker(files, lines, diags)
    with np.errstate(all="ignore"):
        ruleset = checker.run(files[-1].display)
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
