"""The reference parser: lark's LALR parser with its contextual lexer, and syntax-error reports.

It runs only when the fast path (`afford.engine._fastparse`) gives up: on a syntax error, which
it reports exactly as the contextual lexer and the LALR tables see it, or on text the fast
lexer would read differently. Building it means building lark's LALR tables (1-2 s), so it is
built on first use and importing this module (and lark) is left until then.
"""

from __future__ import annotations

import difflib
import re
from collections.abc import Callable
from functools import lru_cache
from typing import cast

from lark import Lark, Token, Transformer, UnexpectedCharacters, UnexpectedInput, v_args
from lark.tree import Meta

from . import _ast as syntax
from ._diagnostics import Diagnostic, RuleError, make_diagnostic
from ._tables import GRAMMAR_PATH
from ._units import UNITS


@lru_cache(maxsize=1)
def parser() -> Lark:
    """The reference LALR parser (contextual lexer, parse tree with positions).

    No on-disk cache (lark's cache file is unpickled, see lark #1178).
    """
    return Lark(
        GRAMMAR_PATH.read_text(encoding="utf-8"),
        parser="lalr",
        propagate_positions=True,
        maybe_placeholders=True,
    )


_WORDS = {
    "NAME": "a name",
    "NUMBER": "a number",
    "STRING": "a string",
    "UNIT": "a unit",
    "STRATEGY": "a validation strategy (1a, 1b, 2a, 2b or 3)",
    "CMP": "a comparison (>=, <=, >, <)",
    "$END": "end of file",
}


def _describe_terminal(name: str) -> str:
    if name in _WORDS:
        return _WORDS[name]
    try:
        term = parser().get_terminal(name)
    except KeyError:
        return name.lower()
    if term.pattern.type == "str":
        return f"`{term.pattern.value}`"
    return name.lower()


def _expected(names: set[str] | frozenset[str]) -> str:
    words = sorted(
        {_describe_terminal(n) for n in names},
        key=lambda w: (not w.startswith("`"), w == "end of file", w),
    )
    if not words:
        return ""
    if len(words) == 1:
        return f"; expected {words[0]}"
    return "; expected " + ", ".join(words[:-1]) + " or " + words[-1]


_NUM_BEFORE = re.compile(r"(\d|\.\d)\s*$")


def _syntax_error(exc: UnexpectedInput, text: str, file: str) -> RuleError:
    lines = {file: text.splitlines()}
    line = getattr(exc, "line", 1) or 1
    col = getattr(exc, "column", 1) or 1
    if isinstance(exc, UnexpectedCharacters):
        pos = cast(int, exc.pos_in_stream)  # lark types it None; its lexer sets the offset
        ch = text[pos] if 0 <= pos < len(text) else "?"
        shown = repr(ch)[1:-1]
        if ch == '"':
            msg = "unterminated string (strings end on the same line)"
        else:
            msg = f"unexpected character `{shown}`" + _expected(exc.allowed or set())
        end = col + 1
    else:
        token = getattr(exc, "token", None)
        expected = getattr(exc, "expected", None) or set()
        ip = getattr(exc, "interactive_parser", None)
        if ip is not None:
            try:  # exact set: lark's `expected` comes after default reductions and is too wide
                expected = ip.accepts() or expected
            except Exception:
                pass
        if token is None or token.type == "$END":
            # lark reports end of input at the last token; point past the end of the text
            line = len(lines[file]) or 1
            col = len(lines[file][-1]) + 1 if lines[file] else 1
            msg = "unexpected end of file" + _expected(expected)
            end = col + 1
        else:
            line, col = token.line or line, token.column or col
            end = (token.end_column or col + 1) if token.end_line == token.line else col + 1
            before = text[: token.start_pos] if token.start_pos is not None else ""
            if token.type == "NAME" and _NUM_BEFORE.search(before):
                close = difflib.get_close_matches(str(token), list(UNITS), n=1)
                hint = f"; did you mean `{close[0]}`?" if close else ""
                msg = f"unknown unit `{token}`{hint} (units: {', '.join(UNITS)})"
            else:
                what = _describe_terminal(token.type)
                shown = f"`{token}`" if what.startswith(("a ", "end")) else what
                msg = f"unexpected {shown}" + _expected(expected)
    span = syntax.Span(file, line, col, line, end)
    return RuleError([make_diagnostic(span, "error", "syntax-error", msg, lines)])


def _tok_span(file: str, tok: Token) -> syntax.Span:
    return syntax.Span(file, tok.line or 0, tok.column or 0, tok.end_line or 0, tok.end_column or 0)


def _unquote(tok: Token) -> str:
    return str(tok)[1:-1]


def _binop(op: str) -> Callable[[_ToAst, Meta, syntax.Expr, syntax.Expr], syntax.BinOp]:
    """The `_ToAst` method building a `BinOp` of ``op``."""

    def method(self: _ToAst, meta: Meta, left: syntax.Expr, right: syntax.Expr) -> syntax.BinOp:
        return syntax.BinOp(op, left, right, self._s(meta))

    return method


@v_args(meta=True, inline=True)
class _ToAst(Transformer):
    def __init__(self, file: str) -> None:
        super().__init__()
        self._file = file

    def _s(self, meta: Meta) -> syntax.Span:
        if meta.empty:
            return syntax.Span(self._file, 0, 0, 0, 0)
        return syntax.Span(self._file, meta.line, meta.column, meta.end_line, meta.end_column)

    def _t(self, tok: Token) -> syntax.Span:
        return _tok_span(self._file, tok)

    # statements
    def start(self, meta, *stmts):
        return tuple(stmts)

    def include(self, meta, path):
        return syntax.Include(_unquote(path), self._s(meta))

    def const(self, meta, name, expr):
        return syntax.Const(str(name), expr, self._s(meta), self._t(name))

    def override(self, meta, name, expr):
        return syntax.Override(str(name), expr, self._s(meta), self._t(name))

    def robot(self, meta, name, *items):
        return syntax.Robot(str(name), tuple(items), self._s(meta))

    def robot_string(self, meta, name, value):
        return syntax.RobotItem(str(name), "string", _unquote(value), self._s(meta))

    def robot_list(self, meta, name, *pairs):
        return syntax.RobotItem(str(name), "list", tuple(pairs), self._s(meta))

    def robot_expr(self, meta, name, expr):
        return syntax.RobotItem(str(name), "expr", expr, self._s(meta))

    def labelled(self, meta, label, value):
        return (str(label), _unquote(value))

    def class_decl(self, meta, name, parent, body):
        return syntax.ClassDecl(
            str(name),
            None if parent is None else str(parent),
            body,
            self._s(meta),
            self._t(name),
            self._t(parent) if parent is not None else self._t(name),
        )

    def class_body(self, meta, *attrs):
        return tuple(attrs)

    def class_attr(self, meta, name, value):
        if value.type == "STRING":
            return syntax.ClassAttr(str(name), _unquote(value), str(value), self._s(meta))
        return syntax.ClassAttr(str(name), float(value), str(value), self._s(meta))

    def affordance(self, meta, name, parent, *items):
        return syntax.Affordance(
            str(name), str(parent), tuple(items), self._s(meta), self._t(name), self._t(parent)
        )

    def override_affordance(self, meta, name, parent, *items):
        return syntax.Affordance(
            str(name),
            str(parent),
            tuple(items),
            self._s(meta),
            self._t(name),
            self._t(parent),
            True,
        )

    def drop_affordance(self, meta, name):
        return syntax.DropAffordance(str(name), self._s(meta), self._t(name))

    def clause(self, meta, shape, cond):
        return syntax.Clause(str(shape), cond, self._s(meta))

    def shape(self, meta, tok):
        return str(tok)

    def dirrel(self, meta, tok):
        return str(tok)

    def validate(self, meta, strategy, shapes, action, along, measure, op, threshold):
        words, action_span = action
        return syntax.Validate(
            str(strategy),
            shapes,
            words,
            along,
            str(measure),
            str(op),
            threshold,
            self._s(meta),
            self._t(strategy),
            action_span,
            self._t(measure),
        )

    def shapes(self, meta, *names):
        return tuple(names)

    def action(self, meta, first, second):
        words = (str(first),) if second is None else (str(first), str(second))
        return words, self._s(meta)

    def confidence(self, meta, *items):
        return syntax.Confidence(tuple(items), self._s(meta))

    def conf_item(self, meta, key, value):
        return syntax.ConfItem(str(key), float(value), str(value), self._s(meta))

    # expressions
    def or_(self, meta, left, right):
        return syntax.Logic("or", left, right, self._s(meta))

    def and_(self, meta, left, right):
        return syntax.Logic("and", left, right, self._s(meta))

    def not_(self, meta, operand):
        return syntax.Not(operand, self._s(meta))

    def compare(self, meta, left, op, right):
        return syntax.Compare(str(op), left, right, self._s(meta))

    def in_range(self, meta, value, lo, hi):
        return syntax.InRange(value, lo, hi, self._s(meta))

    def direction(self, meta, vector, rel, direction, tol):
        return syntax.Direction(rel, vector, direction, tol, self._s(meta))

    add, sub, mul, div = _binop("+"), _binop("-"), _binop("*"), _binop("/")

    def neg(self, meta, operand):
        return syntax.Neg(operand, self._s(meta))

    def quantity(self, meta, number, unit):
        return syntax.Number(
            float(number), str(number), None if unit is None else str(unit), self._s(meta)
        )

    def name(self, meta, tok):
        return syntax.Name(str(tok), self._s(meta))

    def attr(self, meta, obj, name):
        return syntax.Attr(str(obj), str(name), self._s(meta))

    def robot_attr(self, meta, name):
        return syntax.Attr("robot", str(name), self._s(meta))

    def call(self, meta, func, *args):
        return syntax.Call(str(func), tuple(a for a in args if a is not None), self._s(meta))

    def true(self, meta):
        return syntax.Bool(True, self._s(meta))

    def false(self, meta):
        return syntax.Bool(False, self._s(meta))


def parse_reference(text: str, file: str) -> syntax.RuleFile:
    """`parse_rules` by the reference parser (exact syntax errors)."""
    try:
        tree = parser().parse(text)
    except UnexpectedInput as exc:
        raise _syntax_error(exc, text, file) from None
    except RuleError:
        raise
    except Exception as exc:  # lark's own error path can fail (lark #1565): never leak it
        diag = Diagnostic(file, 1, 1, "error", "syntax-error", f"could not parse: {exc}")
        raise RuleError([diag]) from None
    statements = _ToAst(file).transform(tree)
    return syntax.RuleFile(file, statements)
