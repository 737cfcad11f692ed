"""The fast path of `parse_rules`: one regex lexer and our own loop over lark's LALR tables.

Every rule file is parsed here first; on anything unexpected (a character no terminal reads, a
token the tables reject) `parse` returns None and `afford.engine._parser` re-parses with lark's
reference parser, which reports the syntax error. The grammar stays in ``grammar.lark``: the
tables (`Tables`) are lark's own LALR tables for it, read from the reference `Lark` object.

How it is fast (a 500-affordance file: 47 000 tokens, 72 000 reductions in lark):

- *Lexing* (`afford.engine._lexer`) is one ``re.split``, matched and sliced in C; a token's
  terminal is a dict lookup, its line and column one vectorised ``searchsorted``.
- *Parsing* is a tight shift/reduce loop: ``int`` states, one dict per state (terminal or rule
  name -> shift target ``>= 0`` or ``-1 - rule``), tokens pushed as their index. A rule with one
  child that lark would inline (``?expr: and_expr``, ``_stmt: const``) only changes the state, and
  the goto table (`Tables.gotos`) jumps over chains of them: 36 000 reductions are left.
- *Spans*: a node spans its first token to its last (lark's ``propagate_positions``). A third stack
  holds the first token of every stacked value; the last token of a reduced rule is always the one
  before the lookahead. A parenthesised expression is its own node, but starts at ``(`` and ends at
  ``)`` for its parent, as lark's "container" rule has it: it comes for free.
- *Nodes* are built by closures over the token arrays (`afford.engine._builders`), one call per
  reduction.

Where the regex lexer would read a text differently from lark's contextual lexer the tables reject
it and the reference parser decides; ``tests/engine/test_parser_differential.py`` compares both
parsers (trees and every span) on the shipped rules and on generated and random files.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass

from . import _ast as syntax
from ._builders import _builders, _flatten
from ._lexer import KEYWORDS, PUNCT, Tokens, tokenize

__all__ = ["KEYWORDS", "PUNCT", "Reject", "Tables", "Tokens", "parse", "tables", "tokenize"]

#: rules whose value is their one token (``!shape: "plane" | ...``): reducing changes the state only
PASS_THROUGH = frozenset({"shape", "dirrel"})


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


def parse(tb: Tables, text: str, file: str) -> tuple[syntax.Stmt, ...] | None:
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
                if fn is None:  # size 1, the child passes through: only the state changes
                    states[-1] = state = actions[states[-2]][origin]
                elif size == 1:  # the stacks keep their length
                    states[-1] = state = gotos[states[-2]][origin][term]
                    values[-1] = fn(values[-1:], firsts[-1], k - 1)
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
