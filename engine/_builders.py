"""The fast parser's node builders: one closure per grammar rule, called at each reduction.

A rule's builder gets its children (token indices, ``int``, and built values) and its first and
last token, which bound the node's span (lark's ``propagate_positions``). The most frequent
nodes are built inline, setting the slots through their descriptors (`syntax.maker` does the
same for the others): one Python call less per node.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import fields
from typing import Any, TypeVar

from . import _ast as syntax
from ._lexer import Tokens

_tuple_new = tuple.__new__


class _Seq(list):
    """Children of a lark-inlined rule (``_stmt*``, ``("," x)*``), spliced into the parent's."""

    __slots__ = ()


_L = TypeVar("_L", bound=list)


def _splice(out: _L, items) -> _L:
    """Append ``items`` to ``out``, a `_Seq` among them by its elements."""
    for x in items:
        if type(x) is _Seq:
            out.extend(x)
        else:
            out.append(x)
    return out


def _flatten(c: list) -> list:
    return _splice([], c)


def _inline(c: list, f: int, z: int) -> _Seq:
    first = c[0] if c else None
    if type(first) is _Seq:  # left-recursive star: extend in place (each value is used once)
        return _splice(first, c[1:])
    return _splice(_Seq(), c)


_mk = {
    cls.__name__: syntax.maker(cls)
    for cls in (
        syntax.Include, syntax.Const, syntax.Override, syntax.Robot, syntax.RobotItem,
        syntax.ClassDecl, syntax.ClassAttr, syntax.Affordance, syntax.DropAffordance,
        syntax.Clause, syntax.Validate, syntax.Confidence, syntax.ConfItem, syntax.Logic,
        syntax.Not, syntax.Compare, syntax.InRange, syntax.Direction, syntax.BinOp, syntax.Neg,
        syntax.Number, syntax.Name, syntax.Attr, syntax.Call, syntax.Bool,
    )
}  # fmt: skip


def _setters(cls: type) -> tuple[Callable[[Any, Any], None], ...]:
    """The slot setters of a frozen, slotted node class, in field order (as `syntax.maker` uses)."""
    return tuple(cls.__dict__[f.name].__set__ for f in fields(cls))


_NAME_SET = _setters(syntax.Name)
_NUMBER_SET = _setters(syntax.Number)
_LOGIC_SET = _setters(syntax.Logic)
_COMPARE_SET = _setters(syntax.Compare)
_BINOP_SET = _setters(syntax.BinOp)
_new_object = object.__new__


def _builders(file: str, tk: Tokens) -> dict[str, Callable]:
    """Node builders for one file, by rule (or alias) name: ``fn(children, first, last)``.

    Children are token indices (``int``) and built values; ``first`` and ``last`` are the rule's
    first and last token, which bound the node's span.
    """
    T, V, L, C, E = tk.terms, tk.values, tk.lines, tk.cols, tk.end_cols
    Span, new = syntax.Span, _tuple_new
    m = _mk
    Logic, Not, InRange, Direction = m["Logic"], m["Not"], m["InRange"], m["Direction"]
    Neg, Attr = m["Neg"], m["Attr"]

    # the most frequent nodes are built inline (one Python call less than `syntax.maker`'s)
    obj = _new_object
    NameT, NumberT, LogicT = syntax.Name, syntax.Number, syntax.Logic
    CompareT, BinOpT = syntax.Compare, syntax.BinOp
    name_name, name_span = _NAME_SET
    num_value, num_text, num_unit, num_span = _NUMBER_SET
    logic_op, logic_left, logic_right, logic_span = _LOGIC_SET
    cmp_op, cmp_left, cmp_right, cmp_span = _COMPARE_SET
    bin_op, bin_left, bin_right, bin_span = _BINOP_SET

    def span(f: int, z: int) -> syntax.Span:
        return new(Span, (file, L[f], C[f], L[z], E[z]))

    def tok(k: int) -> syntax.Span:
        return new(Span, (file, L[k], C[k], L[k], E[k]))

    def start(c, f, z):
        return tuple(c)

    def include(c, f, z):
        return m["Include"](V[c[1]][1:-1], span(f, z))

    def const(c, f, z):
        return m["Const"](V[c[1]], c[3], span(f, z), tok(c[1]))

    def override(c, f, z):
        return m["Override"](V[c[1]], c[3], span(f, z), tok(c[1]))

    def robot(c, f, z):
        return m["Robot"](V[c[1]], tuple(c[3:-1]), span(f, z))

    def robot_string(c, f, z):
        return m["RobotItem"](V[c[0]], "string", V[c[2]][1:-1], span(f, z))

    def robot_list(c, f, z):
        pairs = tuple((V[lab[0]], V[lab[2]][1:-1]) for lab in c[2::2])
        return m["RobotItem"](V[c[0]], "list", pairs, span(f, z))

    def robot_expr(c, f, z):
        return m["RobotItem"](V[c[0]], "expr", c[2], span(f, z))

    def raw(c, f, z):  # labelled, class_body, shapes: the parent reads the children
        return c

    def class_decl(c, f, z):
        name = c[1]
        parent = c[3] if len(c) > 2 and type(c[2]) is int else None
        attrs = tuple(c[-1][1:-1]) if type(c[-1]) is list else None
        return m["ClassDecl"](
            V[name],
            None if parent is None else V[parent],
            attrs,
            span(f, z),
            tok(name),
            tok(name if parent is None else parent),
        )

    def class_attr(c, f, z):
        value = V[c[2]]
        if T[c[2]] == "STRING":
            return m["ClassAttr"](V[c[0]], value[1:-1], value, span(f, z))
        return m["ClassAttr"](V[c[0]], float(value), value, span(f, z))

    def affordance(c, f, z):
        aff = m["Affordance"]
        return aff(V[c[1]], V[c[3]], tuple(c[5:-1]), span(f, z), tok(c[1]), tok(c[3]), False)

    def override_affordance(c, f, z):  # "override" "affordance" NAME "is" NAME "{" ... "}"
        aff = m["Affordance"]
        return aff(V[c[2]], V[c[4]], tuple(c[6:-1]), span(f, z), tok(c[2]), tok(c[4]), True)

    def drop_affordance(c, f, z):
        return m["DropAffordance"](V[c[2]], span(f, z), tok(c[2]))

    def clause(c, f, z):
        return m["Clause"](V[c[0]], c[2], new(Span, (file, L[f], C[f], L[z], E[z])))

    def action(c, f, z):
        return (tuple(V[k] for k in c[::2]), span(f, z))

    def validate(c, f, z):
        shapes = None
        i = 2
        if T[c[2]] == "ON":
            shapes = tuple(V[k] for k in c[3][::2])
            i = 4
        words, action_span = c[i + 1]
        i += 2
        along = None
        if T[c[i]] == "ALONG":
            along = c[i + 1]
            i += 2
        measure, op, threshold = c[i + 1], c[i + 2], c[i + 3]
        return m["Validate"](
            V[c[1]],
            shapes,
            words,
            along,
            V[measure],
            V[op],
            threshold,
            span(f, z),
            tok(c[1]),
            action_span,
            tok(measure),
        )

    def confidence(c, f, z):
        return m["Confidence"](tuple(c[1::2]), span(f, z))

    def conf_item(c, f, z):
        value = V[c[2]]
        return m["ConfItem"](V[c[0]], float(value), value, span(f, z))

    # expressions: the hot ones build their span inline
    def or_(c, f, z):
        return Logic("or", c[0], c[2], new(Span, (file, L[f], C[f], L[z], E[z])))

    def and_(c, f, z):
        o = obj(LogicT)
        logic_op(o, "and")
        logic_left(o, c[0])
        logic_right(o, c[2])
        logic_span(o, new(Span, (file, L[f], C[f], L[z], E[z])))
        return o

    def not_(c, f, z):
        return Not(c[1], new(Span, (file, L[f], C[f], L[z], E[z])))

    def compare(c, f, z):
        o = obj(CompareT)
        cmp_op(o, V[c[1]])
        cmp_left(o, c[0])
        cmp_right(o, c[2])
        cmp_span(o, new(Span, (file, L[f], C[f], L[z], E[z])))
        return o

    def in_range(c, f, z):
        return InRange(c[0], c[3], c[5], new(Span, (file, L[f], C[f], L[z], E[z])))

    def direction(c, f, z):
        return Direction(V[c[1]], c[0], c[2], c[4], new(Span, (file, L[f], C[f], L[z], E[z])))

    def binary(op):
        def build(c, f, z):
            o = obj(BinOpT)
            bin_op(o, op)
            bin_left(o, c[0])
            bin_right(o, c[2])
            bin_span(o, new(Span, (file, L[f], C[f], L[z], E[z])))
            return o

        return build

    def neg(c, f, z):
        return Neg(c[1], new(Span, (file, L[f], C[f], L[z], E[z])))

    def quantity(c, f, z):
        n = V[f]
        o = obj(NumberT)
        num_value(o, float(n))
        num_text(o, n)
        num_unit(o, V[z] if z != f else None)
        num_span(o, new(Span, (file, L[f], C[f], L[z], E[z])))
        return o

    def name(c, f, z):
        o = obj(NameT)
        name_name(o, V[f])
        name_span(o, new(Span, (file, L[f], C[f], L[f], E[f])))
        return o

    def attr(c, f, z):
        return Attr(V[f], V[z], new(Span, (file, L[f], C[f], L[z], E[z])))

    def robot_attr(c, f, z):
        return Attr("robot", V[z], new(Span, (file, L[f], C[f], L[z], E[z])))

    def call(c, f, z):
        return m["Call"](V[c[0]], tuple(c[2:-1:2]), span(f, z))

    def true(c, f, z):
        return m["Bool"](True, span(f, z))

    def false(c, f, z):
        return m["Bool"](False, span(f, z))

    def unary(c, f, z):  # "(" expr ")": the expression itself, which keeps its own span
        return c[1]

    return {
        "start": start,
        "include": include,
        "const": const,
        "override": override,
        "robot": robot,
        "robot_string": robot_string,
        "robot_list": robot_list,
        "robot_expr": robot_expr,
        "labelled": raw,
        "class_decl": class_decl,
        "class_body": raw,
        "class_attr": class_attr,
        "affordance": affordance,
        "override_affordance": override_affordance,
        "drop_affordance": drop_affordance,
        "clause": clause,
        "shapes": raw,
        "action": action,
        "validate": validate,
        "confidence": confidence,
        "conf_item": conf_item,
        "or_": or_,
        "and_": and_,
        "not_": not_,
        "compare": compare,
        "in_range": in_range,
        "direction": direction,
        "add": binary("+"),
        "sub": binary("-"),
        "mul": binary("*"),
        "div": binary("/"),
        "neg": neg,
        "quantity": quantity,
        "name": name,
        "attr": attr,
        "robot_attr": robot_attr,
        "call": call,
        "true": true,
        "false": false,
        "unary": unary,
        "_inline": _inline,
    }
