"""The fast parser's lexer: one ``re.split`` over the text, terminals found by lookup.

Lexing is one ``re.split`` over a pattern with one group: it returns skipped text and tokens in
turn, matched and sliced in C. A token's terminal is a dict lookup by its text (keywords,
punctuation) or else by its first character; offsets are an ``accumulate`` of the part lengths,
lines from one ``bisect`` per line among the token offsets (no numpy: checking a file
imports none). Only the few tokens that need a second look get a Python loop: ``UNIT`` words (a
unit only right after a number) and ``STRATEGY`` (only after ``validate``: read in the same
match, split afterwards). It agrees with lark's contextual lexer
on every token the parser accepts (``tests/engine/test_parser_differential.py``).
"""

from __future__ import annotations

import re
from bisect import bisect_left
from dataclasses import dataclass
from itertools import accumulate, chain, compress, count, repeat
from operator import add, itemgetter, sub
from typing import cast

KEYWORDS = (
    "include const on override drop robot class is affordance validate along confidence and or "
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

    ``re.split`` does the matching and the slicing in C; every later step is a ``map`` over all
    tokens (``accumulate`` for the offsets, a ``bisect`` per line for the lines: no Python loop per
    token),
    or a loop over the few tokens that need a second look (units after numbers, ``validate``
    with its strategy). No numpy: checking a rule file (``afford rules check``) never imports it.
    """
    parts = _TOKEN.split(text)
    values = parts[1::2]
    terms = list(map(_FIXED.get, values, map(_KIND.get, map(_first, values))))
    if None in terms:  # a character no terminal reads (never inside a comment)
        return None
    offsets = list(accumulate(map(len, parts)))
    starts, ends = offsets[0:-1:2], offsets[1::2]
    if "COMMENT" in terms:
        keep = list(map("COMMENT".__ne__, terms))
        values = list(compress(values, keep))
        terms = list(compress(terms, keep))
        starts = list(compress(starts, keep))
        ends = list(compress(ends, keep))
    for i in compress(count(), map(UNIT_WORDS.__contains__, values)):
        if i and terms[i - 1] == "NUMBER":
            terms[i] = "UNIT"
        elif "^" in values[i]:  # a squared unit where no unit fits
            return None
    if "validate" in text:
        starts, ends = _split_strategies(text, values, terms, starts, ends)
    # line k (0-based) starts after the k newlines before it, at len(lines[:k]) + k; the tokens
    # of a line are those from the first starting at or after its start (tokens never span
    # lines), found by one bisect per line; then each token's line and 1-based column
    line_start = [0, *map(add, accumulate(map(len, text.split("\n")[:-1])), count(1))]
    first = [*map(bisect_left, repeat(starts), line_start), len(starts)]
    per_line = list(map(sub, first[1:], first[:-1]))
    base = list(chain.from_iterable(map(repeat, map(sub, line_start, repeat(1)), per_line)))
    return Tokens(
        cast("list[str]", terms),  # no None: the check above returned
        values,
        list(chain.from_iterable(map(repeat, count(1), per_line))),
        list(map(sub, starts, base)),
        list(map(sub, ends, base)),
    )


def _split_strategies(
    text: str,
    values: list[str],
    terms: list[str | None],
    starts: list[int],
    ends: list[int],
) -> tuple[list[int], list[int]]:
    """Split each ``validate 1a`` token into ``VALIDATE`` and ``STRATEGY`` (lists in place)."""
    at: list[int] = []
    cut: list[int] = []
    for m in _VALIDATE_STRATEGY.finditer(text):
        i = bisect_left(starts, m.start())
        if i < len(values) and starts[i] == m.start() and len(values[i]) > 8:
            at.append(i)  # not text inside a comment or a string
            cut.append(m.end())
    if not at:
        return starts, ends
    v: list[str] = []
    t: list[str | None] = []
    s: list[int] = []
    e: list[int] = []
    prev = 0
    for i, c in zip(at, cut, strict=True):
        strategy = values[i][c - starts[i] :]
        v += values[prev:i]
        v += ("validate", strategy)
        t += terms[prev:i]
        t += ("VALIDATE", "STRATEGY")
        s += starts[prev:i]
        s += (starts[i], c)
        e += ends[prev:i]
        e += (starts[i] + 8, c + len(strategy))
        prev = i + 1
    values[:] = v + values[prev:]
    terms[:] = t + terms[prev:]
    return s + starts[prev:], e + ends[prev:]
