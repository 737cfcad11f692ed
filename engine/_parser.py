"""Text -> `RuleFile`: the LALR parsers (built once per process) and syntax-error reporting.

Two lark LALR parsers are built from the one grammar in ``grammar.lark``:

- the *fast* one (`fast_parser`) parses every file first: a custom lark lexer (one combined
  regex, `_FastLexer`) feeds lark's LALR parser, and a `Transformer` given to `Lark` builds the
  syntax tree during the parse (no parse tree, no ``propagate_positions``: spans are taken from the
  tokens, by the same rule lark's ``propagate_positions`` follows);
- the *reference* one (`parser`: lark's contextual lexer, a parse tree with positions, then
  `_ToAst`) runs only when the fast one fails, so every syntax error is reported exactly as the
  contextual lexer and the LALR tables see it.

The fast lexer agrees with the contextual one on every token the parser accepts: it tries the
terminals in lark's order (names before keywords, a word is a keyword only when it is one whole
word), reads ``UNIT`` only right after a number and ``STRATEGY`` only right after ``validate``, the
only parser states that accept them. Where it would differ the parse fails and the reference parser
decides; ``tests/engine/test_parser.py`` checks both parsers give equal trees and spans.
"""

from __future__ import annotations

import difflib
import gc
import re
import threading
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from pathlib import Path

from lark import Lark, Token, Transformer, UnexpectedCharacters, UnexpectedInput, v_args
from lark.lexer import Lexer
from lark.tree import Meta

from . import _ast as A
from ._ast import new_span
from ._diagnostics import Diagnostic, RuleError, make_diagnostic
from ._units import UNITS

GRAMMAR_PATH = Path(__file__).with_name("grammar.lark")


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
        ch = text[exc.pos_in_stream] if 0 <= exc.pos_in_stream < len(text) else "?"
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
    span = A.Span(file, line, col, line, end)
    return RuleError([make_diagnostic(span, "error", "syntax-error", msg, lines)])


def _tok_span(file: str, tok: Token) -> A.Span:
    return A.Span(file, tok.line or 0, tok.column or 0, tok.end_line or 0, tok.end_column or 0)


def _unquote(tok: Token) -> str:
    return str(tok)[1:-1]


@v_args(meta=True, inline=True)
class _ToAst(Transformer):
    def __init__(self, file: str) -> None:
        super().__init__()
        self._file = file

    def _s(self, meta: Meta) -> A.Span:
        if meta.empty:
            return A.Span(self._file, 0, 0, 0, 0)
        return A.Span(self._file, meta.line, meta.column, meta.end_line, meta.end_column)

    def _t(self, tok: Token) -> A.Span:
        return _tok_span(self._file, tok)

    # statements
    def start(self, meta, *stmts):
        return tuple(stmts)

    def include(self, meta, path):
        return A.Include(_unquote(path), self._s(meta))

    def const(self, meta, name, expr):
        return A.Const(str(name), expr, self._s(meta), self._t(name))

    def override(self, meta, name, expr):
        return A.Override(str(name), expr, self._s(meta), self._t(name))

    def robot(self, meta, name, *items):
        return A.Robot(str(name), tuple(items), self._s(meta))

    def robot_string(self, meta, name, value):
        return A.RobotItem(str(name), "string", _unquote(value), self._s(meta))

    def robot_list(self, meta, name, *pairs):
        return A.RobotItem(str(name), "list", tuple(pairs), self._s(meta))

    def robot_expr(self, meta, name, expr):
        return A.RobotItem(str(name), "expr", expr, self._s(meta))

    def labelled(self, meta, label, value):
        return (str(label), _unquote(value))

    def class_decl(self, meta, name, parent, body):
        return A.ClassDecl(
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
            return A.ClassAttr(str(name), _unquote(value), str(value), self._s(meta))
        return A.ClassAttr(str(name), float(value), str(value), self._s(meta))

    def affordance(self, meta, name, parent, *items):
        return A.Affordance(
            str(name), str(parent), tuple(items), self._s(meta), self._t(name), self._t(parent)
        )

    def clause(self, meta, shape, cond):
        return A.Clause(str(shape), cond, self._s(meta))

    def shape(self, meta, tok):
        return str(tok)

    def dirrel(self, meta, tok):
        return str(tok)

    def validate(self, meta, strategy, shapes, action, along, measure, op, threshold):
        words, action_span = action
        return A.Validate(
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
        return A.Confidence(tuple(items), self._s(meta))

    def conf_item(self, meta, key, value):
        return A.ConfItem(str(key), float(value), str(value), self._s(meta))

    # expressions
    def or_(self, meta, left, right):
        return A.Logic("or", left, right, self._s(meta))

    def and_(self, meta, left, right):
        return A.Logic("and", left, right, self._s(meta))

    def not_(self, meta, operand):
        return A.Not(operand, self._s(meta))

    def compare(self, meta, left, op, right):
        return A.Compare(str(op), left, right, self._s(meta))

    def in_range(self, meta, value, lo, hi):
        return A.InRange(value, lo, hi, self._s(meta))

    def direction(self, meta, vector, rel, direction, tol):
        return A.Direction(rel, vector, direction, tol, self._s(meta))

    def _bin(op):
        def method(self, meta, left, right):
            return A.BinOp(op, left, right, self._s(meta))

        return method

    add, sub, mul, div = _bin("+"), _bin("-"), _bin("*"), _bin("/")

    def neg(self, meta, operand):
        return A.Neg(operand, self._s(meta))

    def quantity(self, meta, number, unit):
        return A.Number(
            float(number), str(number), None if unit is None else str(unit), self._s(meta)
        )

    def name(self, meta, tok):
        return A.Name(str(tok), self._s(meta))

    def attr(self, meta, obj, name):
        return A.Attr(str(obj), str(name), self._s(meta))

    def robot_attr(self, meta, name):
        return A.Attr("robot", str(name), self._s(meta))

    def call(self, meta, func, *args):
        return A.Call(str(func), tuple(a for a in args if a is not None), self._s(meta))

    def true(self, meta):
        return A.Bool(True, self._s(meta))

    def false(self, meta):
        return A.Bool(False, self._s(meta))


class _Fallback(Exception):
    """The fast lexer cannot read the text: the reference parser reports why."""


_KEYWORDS = {
    w: w.upper()
    for w in (
        "include const on override robot class is affordance validate along confidence and or "
        "not in within aligned perpendicular plane cylinder sphere true false"
    ).split()
}
_PUNCT = {
    "=": "EQUAL",
    "{": "LBRACE",
    "}": "RBRACE",
    ",": "COMMA",
    ":": "COLON",
    "[": "LSQB",
    "]": "RSQB",
    "+": "PLUS",
    "-": "MINUS",
    "*": "STAR",
    "/": "SLASH",
    ".": "DOT",
    "(": "LPAR",
    ")": "RPAR",
}
# Whitespace and comments (%ignore); a comment runs to the end of its line (no backtracking).
_SKIP = r"(?:[ \t\f\r\n]+|\#[^\n]*(?![^\n]))*"
# One token after optional skipped text; the alternatives are lark's terminals in lark's order.
_TOKEN = re.compile(
    _SKIP
    + r"""(?:(?P<W>[A-Za-z_][A-Za-z0-9_]*)
    |(?P<N>(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?)
    |(?P<S>"[^"\n]*")
    |(?P<C>>=|<=|>|<)
    |(?P<P>[={},:\[\]+\-*/.()]))""",
    re.VERBOSE,
)
_UNIT_AFTER = re.compile(_SKIP + r"((?:m\^2|cm\^2|mm\^2|mm|cm|m|deg|rad|N|kg|s)(?![A-Za-z0-9_^]))")
_STRATEGY_AFTER = re.compile(_SKIP + r"([0-9][0-9A-Za-z]*)")
_END = re.compile(_SKIP + r"\Z")


def _fast_tokens(text: str) -> list[Token]:
    """Every token of ``text`` with lark's positions; `_Fallback` on anything unexpected."""
    out: list[Token] = []
    append = out.append
    match = _TOKEN.match
    count = text.count
    rfind = text.rfind
    kw = _KEYWORDS.get
    punct = _PUNCT
    new = str.__new__
    pos, line, line_start = 0, 1, 0
    prev = ""
    while True:
        m = None
        if prev == "NUMBER":
            m = _UNIT_AFTER.match(text, pos)
            typ = "UNIT"
        elif prev == "VALIDATE":
            m = _STRATEGY_AFTER.match(text, pos)
            typ = "STRATEGY"
        if m is None:
            m = match(text, pos)
            if m is None or m.lastindex is None:
                if _END.match(text, pos) is None:
                    raise _Fallback
                return out
            g = m.lastgroup
            value = m.group(g)
            if g == "W":
                typ = kw(value, "NAME")
            elif g == "N":
                typ = "NUMBER"
            elif g == "P":
                typ = punct[value]
            elif g == "S":
                typ = "STRING"
            else:
                typ = "CMP"
            start, end = m.span(g)
        else:
            value = m.group(1)
            start, end = m.span(1)
        newlines = count("\n", pos, start)
        if newlines:
            line += newlines
            line_start = rfind("\n", pos, start) + 1
        tok = new(Token, value)
        tok.type = typ
        tok.value = value
        tok.start_pos = start
        tok.end_pos = end
        tok.line = tok.end_line = line
        tok.column = start - line_start + 1
        tok.end_column = end - line_start + 1
        append(tok)
        pos = end
        prev = typ


class _FastLexer(Lexer):
    """lark custom lexer (interface 0: ``lex(text)``) over `_fast_tokens`."""

    def __init__(self, lexer_conf) -> None:
        pass

    def lex(self, text: str):  # type: ignore[override]
        return iter(_fast_tokens(text))


class _Build(Transformer):
    """Callbacks run by lark's LALR parser at each reduction (``Lark(transformer=...)``).

    The parser keeps every token (``keep_all_tokens``), so a node's span runs from its first child
    to its last, as ``propagate_positions`` computes it; a parenthesised expression keeps its own
    span but counts as starting at `(` and ending at `)` for its parent (lark's "container").
    Sub-rules that are not nodes (``labelled``, ``shapes``, ``action``, ``class_body``) return
    their raw children for the parent to read.
    """

    def __init__(self) -> None:
        super().__init__()
        self.file = "<string>"
        self.paren: dict[int, tuple[Token, Token]] = {}

    def reset(self, file: str) -> None:
        self.file = file
        self.paren = {}

    # positions
    def _span(self, first, last) -> A.Span:
        """From the start of ``first`` to the end of ``last`` (tokens or nodes)."""
        paren = self.paren
        if type(first) is Token:
            line, col = first.line, first.column
        else:
            p = paren.get(id(first)) if paren else None
            if p is None:
                sp = first.span
                line, col = sp.line, sp.col
            else:
                line, col = p[0].line, p[0].column
        if type(last) is Token:
            end_line, end_col = last.end_line, last.end_column
        else:
            p = paren.get(id(last)) if paren else None
            if p is None:
                sp = last.span
                end_line, end_col = sp.end_line, sp.end_col
            else:
                end_line, end_col = p[1].end_line, p[1].end_column
        return new_span(self.file, line, col, end_line, end_col)

    def _tok(self, t: Token) -> A.Span:
        return new_span(self.file, t.line, t.column, t.end_line, t.end_column)

    # statements
    def start(self, c):
        return tuple(c)

    def include(self, c):
        return A.Include(c[1][1:-1], self._span(c[0], c[1]))

    def const(self, c):
        return A.Const(c[1].value, c[3], self._span(c[0], c[3]), self._tok(c[1]))

    def override(self, c):
        return A.Override(c[1].value, c[3], self._span(c[0], c[3]), self._tok(c[1]))

    def robot(self, c):
        return A.Robot(c[1].value, tuple(c[3:-1]), self._span(c[0], c[-1]))

    def robot_string(self, c):
        return A.RobotItem(c[0].value, "string", c[2][1:-1], self._span(c[0], c[2]))

    def robot_list(self, c):
        pairs = tuple((str(lab[0]), lab[2][1:-1]) for lab in c[2::2])
        return A.RobotItem(c[0].value, "list", pairs, self._span(c[0], c[-1][-1]))

    def robot_expr(self, c):
        return A.RobotItem(c[0].value, "expr", c[2], self._span(c[0], c[2]))

    def labelled(self, c):
        return c

    def class_decl(self, c):
        name = c[1]
        parent = c[3] if len(c) > 2 and type(c[2]) is Token else None
        body = c[-1] if type(c[-1]) is list else None
        attrs = None if body is None else tuple(body[1:-1])
        last = c[-1] if body is None else body[-1]
        return A.ClassDecl(
            name.value,
            None if parent is None else parent.value,
            attrs,
            self._span(c[0], last),
            self._tok(name),
            self._tok(parent) if parent is not None else self._tok(name),
        )

    def class_body(self, c):
        return c

    def class_attr(self, c):
        value = c[2]
        if value.type == "STRING":
            return A.ClassAttr(c[0].value, value[1:-1], value.value, self._span(c[0], value))
        return A.ClassAttr(c[0].value, float(value), value.value, self._span(c[0], value))

    def affordance(self, c):
        return A.Affordance(
            c[1].value,
            c[3].value,
            tuple(c[5:-1]),
            self._span(c[0], c[-1]),
            self._tok(c[1]),
            self._tok(c[3]),
        )

    def clause(self, c):
        return A.Clause(c[0].value, c[2], self._span(c[0], c[2]))

    def shape(self, c):
        return c[0]

    def dirrel(self, c):
        return c[0]

    def shapes(self, c):
        return c

    def action(self, c):
        return c

    def validate(self, c):
        strategy = c[1]
        i = 2
        shapes = None
        if c[2].type == "ON":
            shapes = tuple(t.value for t in c[3][::2])
            i = 4
        action = c[i + 1]
        i += 2
        along = None
        if type(c[i]) is Token and c[i].type == "ALONG":
            along = c[i + 1]
            i += 2
        measure, op, threshold = c[i + 1], c[i + 2], c[i + 3]
        words = (action[0].value,) if len(action) == 1 else (action[0].value, action[2].value)
        return A.Validate(
            strategy.value,
            shapes,
            words,
            along,
            measure.value,
            op.value,
            threshold,
            self._span(c[0], threshold),
            self._tok(strategy),
            self._span(action[0], action[-1]),
            self._tok(measure),
        )

    def confidence(self, c):
        return A.Confidence(tuple(c[1::2]), self._span(c[0], c[-1]))

    def conf_item(self, c):
        return A.ConfItem(c[0].value, float(c[2]), c[2].value, self._span(c[0], c[2]))

    # expressions
    def or_(self, c):
        return A.Logic("or", c[0], c[2], self._span(c[0], c[2]))

    def and_(self, c):
        return A.Logic("and", c[0], c[2], self._span(c[0], c[2]))

    def not_(self, c):
        return A.Not(c[1], self._span(c[0], c[1]))

    def compare(self, c):
        return A.Compare(c[1].value, c[0], c[2], self._span(c[0], c[2]))

    def in_range(self, c):
        return A.InRange(c[0], c[3], c[5], self._span(c[0], c[6]))

    def direction(self, c):
        return A.Direction(c[1].value, c[0], c[2], c[4], self._span(c[0], c[4]))

    def _bin(op):
        def method(self, c):
            return A.BinOp(op, c[0], c[2], self._span(c[0], c[2]))

        return method

    add, sub, mul, div = _bin("+"), _bin("-"), _bin("*"), _bin("/")

    def neg(self, c):
        return A.Neg(c[1], self._span(c[0], c[1]))

    def quantity(self, c):
        n = c[0]
        if len(c) == 1:
            return A.Number(float(n), n.value, None, self._tok(n))
        return A.Number(float(n), n.value, c[1].value, self._span(n, c[1]))

    def name(self, c):
        t = c[0]
        return A.Name(t.value, new_span(self.file, t.line, t.column, t.end_line, t.end_column))

    def attr(self, c):
        return A.Attr(c[0].value, c[2].value, self._span(c[0], c[2]))

    def robot_attr(self, c):
        return A.Attr("robot", c[2].value, self._span(c[0], c[2]))

    def call(self, c):
        return A.Call(c[0].value, tuple(c[2:-1:2]), self._span(c[0], c[-1]))

    def true(self, c):
        return A.Bool(True, self._tok(c[0]))

    def false(self, c):
        return A.Bool(False, self._tok(c[0]))

    def unary(self, c):  # "(" expr ")": the expression itself, with the parentheses as container
        self.paren[id(c[1])] = (c[0], c[2])
        return c[1]


_FAST_LOCK = threading.Lock()


@contextmanager
def no_gc() -> Iterator[None]:
    """Pause the cyclic garbage collector while a rule file is parsed and compiled.

    Parsing allocates ~10^5 small objects that all stay alive (tokens, nodes, closures); the
    collector would scan them over and over for nothing (a fifth of a cold load's time). The
    previous state is restored, and nothing collectable is lost: it is collected later.
    """
    was = gc.isenabled()
    gc.disable()
    try:
        yield
    finally:
        if was:
            gc.enable()


@lru_cache(maxsize=1)
def fast_parser() -> tuple[Lark, _Build]:
    """The fast LALR parser and its tree builder (use under `_FAST_LOCK`: one builder)."""
    build = _Build()
    lark = Lark(
        GRAMMAR_PATH.read_text(encoding="utf-8"),
        parser="lalr",
        lexer=_FastLexer,
        transformer=build,
        keep_all_tokens=True,
        maybe_placeholders=False,
    )
    # lark names rules with its own Token objects; the LALR loop looks each reduced rule's name up
    # in a dict of plain str, and str == Token runs Token.__eq__ in Python (70k calls for a
    # 500-affordance file, ~7 % of the parse). Plain str names hash and compare the same.
    for rule in lark.rules:
        origin = getattr(rule, "origin", None)
        if origin is not None and type(getattr(origin, "name", "")) is not str:
            origin.name = str(origin.name)
    return lark, build


def _parse_fast(text: str, file: str) -> tuple[A.Stmt, ...] | None:
    """The statements, or None when the reference parser must decide.

    Any failure falls back, even one of the fast path itself (a lark version whose internals
    differ): `test_fast_parser_reads_the_shipped_rules_exactly` fails if the fast path is lost.
    """
    try:
        lark, build = fast_parser()
    except Exception:
        return None
    with _FAST_LOCK:
        build.reset(file)
        try:
            out = lark.parse(text)
        except Exception:  # _Fallback, lark's UnexpectedInput: the reference parser reports it
            return None
        finally:
            build.paren = {}
    return out if type(out) is tuple else None


def parse_rules(text: str, file: str = "<string>") -> A.RuleFile:
    """Parse rule text into a `RuleFile`; any syntax problem raises `RuleError` (one diagnostic)."""
    if not isinstance(text, str):
        raise TypeError("parse_rules takes str; decode bytes first")
    with no_gc():
        statements = _parse_fast(text, file)
    if statements is not None:
        return A.RuleFile(file, statements)
    return _parse_reference(text, file)


def _parse_reference(text: str, file: str) -> A.RuleFile:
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
    return A.RuleFile(file, statements)
