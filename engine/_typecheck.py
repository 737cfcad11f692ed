"""Type checking of values: every expression gets a `Typed` node (its type and compiled form).

One pass both checks and compiles: a quantity carries its dimension and, when the file alone
fixes it (constants, robot fields, literals), its value; a condition over primitive properties
carries the ``ev_*`` function that computes it over columns. Every problem is reported as a
diagnostic and typed `ERR`, so checking goes on and reports all problems of a file at once.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from . import _ast as syntax
from ._diagnostics import Diagnostic, make_diagnostic
from ._format import expr_text
from ._loading import SourceFile
from ._model import Leaf, new_leaf
from ._nodes import (
    ARITH,
    ERR,
    REDUCTIONS,
    Typed,
    ev_abs,
    ev_angle,
    ev_binary,
    ev_column,
    ev_flag,
    ev_neg,
    ev_reduce,
    ev_up,
    kind_name,
    new_typed,
)
from ._props import DIRECTIONS, FUNCTIONS, PROPS
from ._units import ANGLE, DIMENSIONLESS, UNITS, Dim, dim_name, div, mul


def did_you_mean(name: str, options) -> str:
    """``; did you mean `x`?`` for the option closest to a misspelt ``name``, else ``""``."""
    import difflib  # only a file with a misspelt name needs it

    close = difflib.get_close_matches(name, sorted(set(options)), n=1, cutoff=0.6)
    return f"; did you mean `{close[0]}`?" if close else ""


@dataclass
class _ConstDef:
    """A constant, the override that replaces it (if any) and its value once typed."""

    node: syntax.Const
    file: SourceFile
    override: syntax.Override | None = None
    override_file: SourceFile | None = None
    used: bool = False
    value: Typed | None = None
    busy: bool = False


class ExprChecker:
    """Types (and so compiles) expressions: constants, robot fields, conditions.

    The state every later stage shares lives here: the files, the diagnostics gathered so far,
    the constants and the robot block found by `DeclarationChecker.gather`. Expressions are
    dispatched on their node class through `DISPATCH` (one dict lookup, no ``isinstance`` chain).
    """

    def __init__(self, files: list[SourceFile], lines, diags: list[Diagnostic]) -> None:
        self.files = files
        self.lines = lines
        self.diags = diags
        self.consts: dict[str, _ConstDef] = {}
        self.robot: syntax.Robot | None = None
        self.robot_file: SourceFile | None = None
        self.robot_values: dict[str, Typed] = {}
        self.robot_busy: set[str] = set()
        # the leaves of the clause being compiled (None outside clauses), and whether the
        # expression being typed sits under an odd number of `not`
        self.leaves: list[Leaf] | None = None
        self.negated = False
        # memoised types: a property or direction read, a literal, a product's dimension
        self._name_t: dict[str, Typed] = {}
        self._number_t: dict[tuple[float, str | None], Typed] = {}
        self._dims: dict[tuple[str, Dim, Dim], Dim] = {}
        self._prop_t: dict[tuple[str, str | None], Typed] = {}
        self._robot_items: dict[str, syntax.RobotItem] | None = None

    # diagnostics
    def err(self, span: syntax.Span, code: str, msg: str) -> None:
        self.diags.append(make_diagnostic(span, "error", code, msg, self.lines))

    def warn(self, span: syntax.Span, code: str, msg: str) -> None:
        self.diags.append(make_diagnostic(span, "warning", code, msg, self.lines))

    @staticmethod
    def _where(span: syntax.Span) -> str:
        return f"{span.file}:{span.line}"

    # constants and robot fields
    def const_value(self, name: str, span: syntax.Span) -> Typed:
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
                    f"override of `{name}` is {kind_name(value)} but the constant is "
                    f"{kind_name(base)} ({self._where(d.node.span)})",
                )
                value = ERR
        if value.kind not in ("qty", "bool", "err"):
            self.err(
                d.node.expr.span,
                "type-mismatch",
                f"constant `{name}` must be a quantity or a condition, not {kind_name(value)}",
            )
            value = ERR
        d.busy = False
        d.value = value
        return value

    def robot_value(self, node: syntax.Attr) -> Typed:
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
                + did_you_mean(node.name, items),
            )
            return ERR
        if isinstance(it.value, (str, tuple)):  # kind "string" or "list"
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
        v = self.typed(it.value, None, f"robot field `{node.name}`")
        self.robot_busy.discard(node.name)
        self.robot_values[node.name] = v
        return v

    # expressions
    def typed(self, e: syntax.Expr, shape: str | None, ctx: str) -> Typed:
        return DISPATCH[type(e)](self, e, shape, ctx)

    def _number(self, e: syntax.Number, shape: str | None, ctx: str) -> Typed:
        key = (e.value, e.unit)
        t = self._number_t.get(key)
        if t is None:
            if e.unit is None:
                t = Typed("qty", DIMENSIONLESS, e.value)
            else:
                factor, dim = UNITS[e.unit]
                t = Typed("qty", dim, e.value * factor)
            self._number_t[key] = t
        return t

    def _bool(self, e: syntax.Bool, shape: str | None, ctx: str) -> Typed:
        return Typed("bool", const=e.value)

    def _attr(self, e: syntax.Attr, shape: str | None, ctx: str) -> Typed:
        if e.obj != "robot":
            self.err(e.span, "unknown-name", f"`{e.obj}.{e.name}`: only `robot.FIELD` has fields")
            return ERR
        return self.robot_value(e)

    def _neg(self, e: syntax.Neg, shape: str | None, ctx: str) -> Typed:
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
            return Typed(t.kind, t.dim, -t.const)
        return Typed(
            t.kind, t.dim, eval_fn=ev_neg, directed=t.directed, uses_props=t.uses_props, first=t
        )

    def _name(self, e: syntax.Name, shape: str | None, ctx: str) -> Typed:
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
                return Typed("bool", eval_fn=ev_flag, uses_props=True, param=name, leaf_index=idx)
            t = self._name_t.get(name)
            if t is None:
                t = self._name_t[name] = Typed(
                    prop.kind,
                    prop.dim,
                    eval_fn=ev_column,
                    directed=prop.directed,
                    uses_props=True,
                    param=name,
                )
            if prop.kind != "bool":  # a condition is recorded as a leaf wherever it is read
                self._prop_t[(name, shape)] = t
            return t
        if e.name in DIRECTIONS:
            t = self._name_t.get(e.name)
            if t is None:
                sign = 1.0 if e.name == "up" else -1.0
                t = self._name_t[e.name] = Typed("vec", eval_fn=ev_up, param=sign)
            return t
        options = [*self.consts, *DIRECTIONS]
        if shape is not None:
            options += [n for n, p in PROPS.items() if shape in p.shapes]
        if e.name == "robot":
            self.err(e.span, "unknown-name", "`robot` alone is not a value; use `robot.FIELD`")
        else:
            self.err(
                e.span, "unknown-name", f"unknown name `{e.name}`" + did_you_mean(e.name, options)
            )
        return ERR

    def _call(self, e: syntax.Call, shape: str | None, ctx: str) -> Typed:
        if e.func not in FUNCTIONS:
            self.err(
                e.span,
                "unknown-name",
                f"unknown function `{e.func}` (functions: {', '.join(FUNCTIONS)})"
                + did_you_mean(e.func, FUNCTIONS),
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
            return Typed(
                "qty",
                ANGLE,
                eval_fn=ev_angle,
                uses_props=uses,
                first=a,
                second=b,
                param=und,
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
                return Typed("qty", dim, abs(a.const))
            return Typed("qty", dim, eval_fn=ev_abs, uses_props=uses, first=a)
        red = REDUCTIONS[e.func]
        if all(a.is_const for a in args):
            return Typed(
                "qty", dim, float((min if e.func == "min" else max)(a.const for a in args))
            )

        return Typed("qty", dim, eval_fn=ev_reduce, uses_props=uses, first=tuple(args), param=red)

    def _binop(self, e: syntax.BinOp, shape: str | None, ctx: str) -> Typed:
        a = DISPATCH[type(e.left)](self, e.left, shape, ctx)
        b = DISPATCH[type(e.right)](self, e.right, shape, ctx)
        if a.kind != "qty" or b.kind != "qty":
            if a.kind == "err" or b.kind == "err":
                return ERR
            bad = e.left if a.kind != "qty" else e.right
            self.err(
                bad.span,
                "type-mismatch",
                f"`{e.op}` needs quantities; `{expr_text(bad)}` is "
                f"{kind_name(a if a.kind != 'qty' else b)}",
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
            known = self._dims.get(key)
            if known is None:
                known = self._dims[key] = (mul if op == "*" else div)(a.dim, b.dim)
            dim = known
        x, y = a.const, b.const
        if x is not None and y is not None:
            if op == "/" and y == 0:
                self.err(e.span, "invalid-value", f"division by zero in {ctx}")
                return ERR
            v = x + y if op == "+" else x - y if op == "-" else x * y if op == "*" else x / y
            return new_typed(
                Typed, ("qty", dim, float(v), None, True, False, None, None, None, None, None)
            )
        return new_typed(
            Typed, ("qty", dim, None, ev_binary, True, True, a, b, None, ARITH[op], None)
        )

    def _record(self, e, kind: str, dim: Dim, op: str = "") -> int | None:
        leaves = self.leaves
        if leaves is None:
            return None
        idx = len(leaves)
        leaves.append(new_leaf(idx, e, kind, dim, self.negated, e.span.line, op, None))
        return idx


#: the typing method of each expression node class; `afford.engine._conditions` adds the
#: conditions' (``and``/``or``/``not``, comparisons, ranges, ``aligned``/``perpendicular``)
DISPATCH: dict[type, Callable[..., Typed]] = {
    syntax.Number: ExprChecker._number,
    syntax.Bool: ExprChecker._bool,
    syntax.Name: ExprChecker._name,
    syntax.Attr: ExprChecker._attr,
    syntax.Call: ExprChecker._call,
    syntax.Neg: ExprChecker._neg,
    syntax.BinOp: ExprChecker._binop,
}
