"""The fast path of `parse_rules`: one regex lexer and our own loop over lark's LALR tables.

Every rule file is parsed here first; on anything unexpected (a character no terminal reads, a
token the tables reject) `parse` returns None and `afford.engine._parser` re-parses with lark's
reference parser, which reports the syntax error. The grammar stays in ``grammar.lark``: the
tables (`Tables`) are lark's own LALR tables for it, read from the reference `Lark` object.

How it is fast (a 500-affordance file: 47 000 tokens, 72 000 reductions in lark):

- *Lexing* is one ``re.split`` over a pattern with one group: it returns skipped text and
  tokens in turn, matched and sliced in C. A token's terminal is a dict lookup by its text
  (keywords, punctuation) or else by its first character; offsets are a ``cumsum`` of the part
  lengths, lines and columns one vectorised ``searchsorted``. Only the few tokens that need a
  second look get a Python loop: ``UNIT`` words (a unit only right after a number) and
  ``STRATEGY`` (only after ``validate``: read in the same match, split afterwards).
- *Parsing* is a tight shift/reduce loop: ``int`` states, one dict per state (terminal or rule
  name -> shift target ``>= 0`` or ``-1 - rule``), tokens pushed as their index. A rule with one
  child that lark would inline (``?expr: and_expr``, ``_stmt: const``) only changes the state, and
  the goto table (`Tables.gotos`) jumps over chains of them: 36 000 reductions are left.
- *Spans*: a node spans its first token to its last (lark's ``propagate_positions``). A third stack
  holds the first token of every stacked value; the last token of a reduced rule is always the one
  before the lookahead. A parenthesised expression is its own node, but starts at ``(`` and ends at
  ``)`` for its parent, as lark's "container" rule has it: it comes for free.
- *Nodes* are built by closures over the token arrays (`_builders`), one call per reduction.

Where the regex lexer would read a text differently from lark's contextual lexer the tables reject
it and the reference parser decides; ``tests/engine/test_parser_differential.py`` compares both
parsers (trees and every span) on the shipped rules and on generated and random files.
"""

from __future__ import annotations

import re
from collections.abc import Callable
from dataclasses import dataclass, fields
from itertools import compress
from operator import itemgetter
from typing import Any

import numpy as np

from . import _ast as A

KEYWORDS = (
    "include const on override robot class is affordance validate along confidence and or "
    "not in within aligned perpendicular plane cylinder sphere true false"
).split()
PUNCT = {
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
#: rules whose value is their one token (``!shape: "plane" | ...``): reducing changes the state only
PASS_THROUGH = frozenset({"shape", "dirrel"})
#: ``UNIT`` words: a unit right after a number, a name anywhere else (lark's contextual lexer)
UNIT_WORDS = frozenset("m^2 cm^2 mm^2 mm cm m deg rad N kg s".split())
# Whitespace and comments (%ignore); a comment runs to the end of its line. Possessive: skipped
# text is never given back (no backtracking).
SKIP = r"[ \t\f\r\n]*+(?:\#[^\n]*+[ \t\f\r\n]*+)*+"
NUMBER = r"(?:\d+(?:\.\d*)?|\.\d+)(?:[eE][+-]?\d+)?"


def _token_pattern() -> re.Pattern[str]:
    """The lexer regex: one group, so ``split`` alternates skipped text and tokens.

    Alternatives in lark's order: ``validate`` with the strategy after it (``STRATEGY`` only
    follows ``validate``: read in the same match, split afterwards), squared units (a ``^`` is
    read nowhere else), words, numbers, strings, comparisons, comments (dropped afterwards), and
    any other single character (a token no terminal reads: the reference parser reports it). A
    match never fails, so the skipped text between tokens is whitespace only.
    """
    alts = [
        rf"validate(?![A-Za-z0-9_])(?:{SKIP}[0-9][0-9A-Za-z]*)?",
        r"(?:mm|cm|m)\^2(?![A-Za-z0-9_^])",
        r"[A-Za-z_][A-Za-z0-9_]*",
        NUMBER,
        r'"[^"\n]*"',
        r"[<>]=?",
        r"\#[^\n]*",
        r"[^ \t\f\r\n]",
    ]
    return re.compile("(" + "|".join(alts) + ")")


_TOKEN = _token_pattern()
# where a `validate` token with its strategy starts, and (its end) where the strategy starts
_VALIDATE_STRATEGY = re.compile(rf"validate(?![A-Za-z0-9_]){SKIP}(?=[0-9])")
# the terminal of a token: by its whole text (keywords, punctuation) or else by its first character
_FIXED = {w: w.upper() for w in KEYWORDS} | PUNCT | {'"': None}
_KIND = (
    dict.fromkeys("ABCDEFGHIJKLMNOPQRSTUVWXYZabcdefghijklmnopqrstuvwxyz_", "NAME")
    | dict.fromkeys("0123456789.", "NUMBER")
    | {'"': "STRING", "<": "CMP", ">": "CMP", "#": "COMMENT"}
)
_first = itemgetter(0)
_tuple_new = tuple.__new__


@dataclass(frozen=True, slots=True)
class Tokens:
    """Parallel per-token lists: terminal name, text, line, column, end column (1-based)."""

    terms: list[str]
    values: list[str]
    lines: list[int]
    cols: list[int]
    end_cols: list[int]


def tokenize(text: str) -> Tokens | None:
    """The tokens of ``text``, or None if a character starts no terminal.

    ``re.split`` does the matching and the slicing in C; every later step is a ``map`` or a
    numpy operation over all tokens, or a loop over the few tokens that need a second look
    (units after numbers, ``validate`` with its strategy).
    """
    parts = _TOKEN.split(text)
    values = parts[1::2]
    terms = list(map(_FIXED.get, values, map(_KIND.get, map(_first, values))))
    offsets = np.cumsum(np.fromiter(map(len, parts), np.int64, len(parts)))
    starts, ends = offsets[0:-1:2], offsets[1::2]
    if None in terms:  # a character no terminal reads (never inside a comment)
        return None
    if "COMMENT" in terms:
        keep = list(map("COMMENT".__ne__, terms))
        values = list(compress(values, keep))
        terms = list(compress(terms, keep))
        kept = np.array(keep, bool)
        starts, ends = starts[kept], ends[kept]
    n = len(values)
    units = np.fromiter(map(UNIT_WORDS.__contains__, values), bool, n)
    for i in np.flatnonzero(units).tolist():
        if i and terms[i - 1] == "NUMBER":
            terms[i] = "UNIT"
        elif "^" in values[i]:  # a squared unit where no unit fits
            return None
    if "validate" in text:
        starts, ends = _split_strategies(text, values, terms, starts, ends)
    # 1-based line of each token: newlines before it; tokens never span lines
    if text.isascii():
        newlines = np.flatnonzero(np.frombuffer(text.encode("ascii"), np.uint8) == 10)
    else:
        newlines = np.flatnonzero(np.frombuffer(text.encode("utf-32-le"), np.uint32) == 10)
    line0 = np.searchsorted(newlines, starts)
    line_start = np.concatenate(([0], newlines + 1))[line0]
    return Tokens(
        terms,
        values,
        (line0 + 1).tolist(),
        (starts - line_start + 1).tolist(),
        (ends - line_start + 1).tolist(),
    )


def _split_strategies(text, values, terms, starts, ends):
    """Split each ``validate 1a`` token into ``VALIDATE`` and ``STRATEGY`` (lists in place)."""
    at, cut = [], []
    for m in _VALIDATE_STRATEGY.finditer(text):
        i = int(np.searchsorted(starts, m.start()))
        if i < len(values) and starts[i] == m.start() and len(values[i]) > 8:
            at.append(i)  # not text inside a comment or a string
            cut.append(m.end())
    if not at:
        return starts, ends
    strategies = [values[i][c - starts[i] :] for i, c in zip(at, cut, strict=True)]
    prev, v, t = 0, [], []
    for i, s in zip(at, strategies, strict=True):
        v += values[prev:i]
        v += ("validate", s)
        t += terms[prev:i]
        t += ("VALIDATE", "STRATEGY")
        prev = i + 1
    values[:] = v + values[prev:]
    terms[:] = t + terms[prev:]
    idx = np.array(at) + 1
    cut = np.array(cut)
    ends = ends.copy()
    ends[idx - 1] = starts[idx - 1] + 8
    starts = np.insert(starts, idx, cut)
    ends = np.insert(ends, idx, cut + np.fromiter(map(len, strategies), np.int64, len(at)))
    return starts, ends


# ---- LALR tables ---------------------------------------------------------------------------


@dataclass(frozen=True, slots=True)
class Tables:
    """lark's LALR tables for the grammar, in the form the loop reads.

    ``actions[state][symbol]``: a shift (or goto) target ``>= 0``, or ``-1 - r`` to reduce by
    rule ``r``. ``rules[r]``: (number of children, rule name, builder name or None when the rule
    passes its one child through, indices of children that are lark-inlined rules).

    ``gotos[state][rule name][lookahead]``: the state after a reduction to ``rule name`` uncovers
    ``state``, past every pass-through reduction that follows with that lookahead (``?sum:
    product`` and the like change neither the values nor the first tokens: ~half of all
    reductions). A lookahead missing there is a syntax error.
    """

    actions: list[dict[str, int]]
    gotos: list[dict[str, dict[str, int]]]
    start: int
    end: int
    rules: list[tuple[int, str, str | None, tuple[int, ...]]]


def tables(lark_parser) -> Tables:
    """Read the tables of a ``Lark(..., parser="lalr")`` built from ``grammar.lark``."""
    pt = lark_parser.parser.parser.parser.parse_table
    rules = list(lark_parser.rules)
    index = {id(r): i for i, r in enumerate(rules)}
    n_states = max(pt.states) + 1
    actions: list[dict[str, int]] = [{} for _ in range(n_states)]
    for state, acts in pt.states.items():
        for sym, (action, arg) in acts.items():
            if action.name == "Shift":
                actions[state][str(sym)] = int(arg)
            else:
                actions[state][str(sym)] = -1 - index[id(arg)]
    out = []
    for r in rules:
        origin = str(r.origin.name)
        size = len(r.expansion)
        spliced = tuple(
            i
            for i, sym in enumerate(r.expansion)
            if not sym.is_term and str(sym.name).startswith("_")
        )
        if origin.startswith("_"):
            build = None if size == 1 else "_inline"  # lark splices it into its parent
        elif size == 1 and r.alias is None and (r.options.expand1 or origin in PASS_THROUGH):
            build = None
        else:
            build = str(r.alias or origin)
        out.append((size, origin, build, spliced))
    end = int(pt.end_states["start"])
    terminals = [str(t.name) for t in lark_parser.terminals] + ["$END"]
    gotos: list[dict[str, dict[str, int]]] = []
    for below, acts in enumerate(actions):
        per_rule: dict[str, dict[str, int]] = {}
        for sym, target in acts.items():
            if sym in terminals:
                continue
            per_lookahead = {}
            for t in terminals:
                s = target
                while True:
                    a = actions[s].get(t)
                    if a is None or a >= 0 or out[-1 - a][2] is not None or out[-1 - a][0] != 1:
                        break
                    s = actions[below][out[-1 - a][1]]  # pass-through: goto from `below`
                if s == end or t in actions[s]:
                    per_lookahead[t] = s
            per_rule[sym] = per_lookahead
        gotos.append(per_rule)
    return Tables(actions, gotos, int(pt.start_states["start"]), end, out)


class _Seq(list):
    """Children of a lark-inlined rule (``_stmt*``, ``("," x)*``), spliced into the parent's."""

    __slots__ = ()


def _splice(out: list, items) -> list:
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
    cls.__name__: A.maker(cls)
    for cls in (
        A.Include, A.Const, A.Override, A.Robot, A.RobotItem, A.ClassDecl, A.ClassAttr,
        A.Affordance, A.Clause, A.Validate, A.Confidence, A.ConfItem, A.Logic, A.Not, A.Compare,
        A.InRange, A.Direction, A.BinOp, A.Neg, A.Number, A.Name, A.Attr, A.Call, A.Bool,
    )
}  # fmt: skip


def _setters(cls: type) -> tuple[Callable[[Any, Any], None], ...]:
    """The slot setters of a frozen, slotted node class, in field order (as `A.maker` uses)."""
    return tuple(cls.__dict__[f.name].__set__ for f in fields(cls))


_NAME_SET = _setters(A.Name)
_NUMBER_SET = _setters(A.Number)
_LOGIC_SET = _setters(A.Logic)
_COMPARE_SET = _setters(A.Compare)
_BINOP_SET = _setters(A.BinOp)
_new_object = object.__new__


def _builders(file: str, tk: Tokens) -> dict[str, Callable]:
    """Node builders for one file, by rule (or alias) name: ``fn(children, first, last)``.

    Children are token indices (``int``) and built values; ``first`` and ``last`` are the rule's
    first and last token, which bound the node's span.
    """
    T, V, L, C, E = tk.terms, tk.values, tk.lines, tk.cols, tk.end_cols
    Span, new = A.Span, _tuple_new
    m = _mk
    Logic, Not, InRange, Direction = m["Logic"], m["Not"], m["InRange"], m["Direction"]
    Neg, Attr = m["Neg"], m["Attr"]

    # the most frequent nodes are built inline (one Python call less than `A.maker`'s)
    obj = _new_object
    NameT, NumberT, LogicT, CompareT, BinOpT = A.Name, A.Number, A.Logic, A.Compare, A.BinOp
    name_name, name_span = _NAME_SET
    num_value, num_text, num_unit, num_span = _NUMBER_SET
    logic_op, logic_left, logic_right, logic_span = _LOGIC_SET
    cmp_op, cmp_left, cmp_right, cmp_span = _COMPARE_SET
    bin_op, bin_left, bin_right, bin_span = _BINOP_SET

    def span(f: int, z: int) -> A.Span:
        return new(Span, (file, L[f], C[f], L[z], E[z]))

    def tok(k: int) -> A.Span:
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
        return m["Affordance"](V[c[1]], V[c[3]], tuple(c[5:-1]), span(f, z), tok(c[1]), tok(c[3]))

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


def _callbacks(tb: Tables, file: str, tk: Tokens) -> list[tuple[int, str, Callable | None]]:
    """Per rule, (size, name, callback) in the order the loop indexes them (``-1 - r``)."""
    fns = _builders(file, tk)
    out = []
    for size, origin, build, spliced in tb.rules:
        fn = None if build is None else fns[build]
        if fn is not None and spliced and build != "_inline":
            fn = (lambda g: lambda c, f, z: g(_flatten(c), f, z))(fn)
        out.append((size, origin, fn))
    out.reverse()  # index -1 - r reads rule r
    return out


class Reject(Exception):
    """The tables reject a token: the reference parser must report the error."""


def parse(tb: Tables, text: str, file: str) -> tuple[A.Stmt, ...] | None:
    """The statements of ``text``, or None when the reference parser must decide."""
    tk = tokenize(text)
    if tk is None:
        return None
    red = _callbacks(tb, file, tk)
    actions, gotos = tb.actions, tb.gotos
    states = [tb.start]
    values: list = []
    firsts: list[int] = []
    spush, vpush, fpush = states.append, values.append, firsts.append
    state = tb.start
    k = -1
    try:
        for k, term in enumerate(tk.terms):
            a = actions[state][term]
            while a < 0:  # reduce, then look at the same token again
                size, origin, fn = red[a]
                if size == 1:  # the stacks keep their length
                    if fn is None:  # the child passes through: only the state changes
                        state = actions[states[-2]][origin]
                    else:
                        state = gotos[states[-2]][origin][term]
                        values[-1] = fn(values[-1:], firsts[-1], k - 1)
                    states[-1] = state
                elif size:
                    f = firsts[-size]
                    c = values[-size:]
                    del values[-size:], states[-size:], firsts[-size:]
                    state = gotos[states[-1]][origin][term]
                    spush(state)
                    vpush(fn(c, f, k - 1))
                    fpush(f)
                else:
                    state = gotos[state][origin][term]
                    spush(state)
                    vpush(fn([], k, k - 1))
                    fpush(k)
                a = actions[state][term]
            state = a  # shift
            spush(a)
            vpush(k)
            fpush(k)
        k += 1
        end = tb.end
        while state != end:
            a = actions[state]["$END"]
            if a >= 0:
                raise Reject
            size, origin, fn = red[a]
            if size:
                f = firsts[-size]
                c = values[-size:]
                del values[-size:], states[-size:], firsts[-size:]
            else:
                f, c = k, []
            state = gotos[states[-1]][origin]["$END"]
            spush(state)
            vpush(c[0] if fn is None else fn(c, f, k - 1))
            fpush(f)
    except (KeyError, Reject):
        return None
    out = values[-1]
    return out if type(out) is tuple else None
