"""Text -> `RuleFile`: the fast parser, the reference LALR parser and syntax-error reporting.

- The *fast* path (`afford.engine._fastparse`: one regex lexer and our own shift/reduce loop
  over lark's LALR tables for ``grammar.lark``, building the syntax tree as it reduces) parses
  every file first.
- The *reference* parser (`afford.engine._reference`: lark's contextual lexer, a parse tree with
  positions, then `_ToAst`) runs only when the fast path gives up, so every syntax error is
  reported exactly as the contextual lexer and the LALR tables see it. It and lark are imported
  on first use: loading a correct file needs neither (the tables ship built, `_tables`).

The fast lexer agrees with the contextual one on every token the parser accepts: it tries the
terminals in lark's order (names before keywords, a word is a keyword only when it is one whole
word), reads ``UNIT`` only right after a number and ``STRATEGY`` only right after ``validate``, the
only parser states that accept them. Where it would differ the parse fails and the reference parser
decides; ``tests/engine/test_parser.py`` and ``test_parser_differential.py`` check both parsers
give equal trees and spans.
"""

from __future__ import annotations

import gc
from collections.abc import Iterator
from contextlib import contextmanager
from functools import lru_cache
from typing import TYPE_CHECKING

from . import _ast as syntax
from ._fastparse import KEYWORDS, PUNCT, Tables, tables
from ._fastparse import parse as fast_parse
from ._tables import GRAMMAR_PATH

if TYPE_CHECKING:
    from lark import Lark

__all__ = ["GRAMMAR_PATH", "no_gc", "parse_rules", "parser"]


def parser() -> Lark:
    """The reference LALR parser (`afford.engine._reference`), built on first use."""
    from ._reference import parser as reference_parser

    return reference_parser()


_KEYWORDS = {w: w.upper() for w in KEYWORDS}
_PUNCT = PUNCT


#: `no_gc` hands what a large load allocated straight to the oldest GC generation (see there);
#: `_set_gc_promotion(False)` turns it off (the bench measures the pause it saves)
PROMOTE_TO_OLDEST = True
_PROMOTE_MIN_OBJECTS = 20_000


@contextmanager
def no_gc() -> Iterator[None]:
    """Pause the cyclic garbage collector while a rule file is parsed and compiled.

    Parsing allocates ~10^5 small objects that all stay alive (tokens, nodes, compiled
    conditions); the collector would scan them over and over for nothing. The previous state is
    restored, and nothing collectable is lost: it is collected later.

    A rule set lives as long as the program uses it, so its objects belong in the oldest
    generation. Left to the collector they get there through a young and then a middle
    collection that each scan all of them: for a 500-affordance file ~13 ms at the end of the
    load and a ~20 ms pause within the program's next few thousand allocations (say, the
    first queries after a reload). With `PROMOTE_TO_OLDEST` (the default), a load that
    allocated more than `_PROMOTE_MIN_OBJECTS` objects hands them to the oldest generation when
    it ends instead (``gc.freeze()`` then ``gc.unfreeze()``: two list splices). Only the load's
    own objects move: the young generations are collected first (`gc.collect(1)`, the program's
    young objects only, which a collection would reach soon anyway). A load leaves no reference
    cycles, so nothing it drops waits in the oldest generation (``tests/engine/test_no_gc.py``).
    Skipped when the program froze objects of its own (``gc.get_freeze_count()``: ``unfreeze``
    would release them) or had the collector disabled.
    """
    was = gc.isenabled()
    promote = was and PROMOTE_TO_OLDEST and gc.get_freeze_count() == 0
    if promote:
        gc.collect(1)
    gc.disable()
    try:
        yield
    finally:
        if was:
            if promote and gc.get_count()[0] > _PROMOTE_MIN_OBJECTS and not gc.get_freeze_count():
                gc.freeze()
                gc.unfreeze()
            gc.enable()


def _set_gc_promotion(enabled: bool) -> None:
    """Whether large rule loads hand their objects to the oldest GC generation (default: yes).

    See `no_gc`. Turn it off if the program manages the collector's generations itself.
    """
    global PROMOTE_TO_OLDEST
    PROMOTE_TO_OLDEST = bool(enabled)


@lru_cache(maxsize=1)
def fast_tables() -> Tables:
    """The LALR tables of ``grammar.lark`` for `afford.engine._fastparse`, read once.

    The shipped ones (`afford.engine._tables`) when they match the grammar, which keeps lark's
    1-2 s table construction out of a fresh process; otherwise built from the reference parser.
    """
    from ._tables import shipped_tables

    shipped = shipped_tables(GRAMMAR_PATH.read_text(encoding="utf-8"))
    return shipped if shipped is not None else tables(parser())


def _parse_fast(text: str, file: str) -> tuple[syntax.Stmt, ...] | None:
    """The statements, or None when the reference parser must decide.

    Any failure falls back, even one of the fast path itself (a lark version whose internals
    differ): `test_fast_parser_reads_the_shipped_rules_exactly` fails if the fast path is lost.
    """
    try:
        return fast_parse(fast_tables(), text, file)
    except Exception:
        return None


def parse_rules(text: str, file: str = "<string>") -> syntax.RuleFile:
    """Parse rule text into a `RuleFile`; any syntax problem raises `RuleError` (one diagnostic)."""
    if not isinstance(text, str):
        raise TypeError("parse_rules takes str; decode bytes first")
    with no_gc():
        statements = _parse_fast(text, file)
    if statements is not None:
        return syntax.RuleFile(file, statements)
    return _parse_reference(text, file)


def _parse_reference(text: str, file: str) -> syntax.RuleFile:
    """`parse_rules` by the reference parser (exact syntax errors)."""
    from ._reference import parse_reference

    return parse_reference(text, file)
