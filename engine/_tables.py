"""The fast parser's LALR tables, shipped built: ``grammar_tables.json`` beside ``grammar.lark``.

Building lark's LALR tables for ``grammar.lark`` takes 1-2 s, longer than everything else a
fresh ``afford rules check`` does. The tables the fast parser reads (`Tables`) are plain data,
so they are generated once from the grammar and shipped as JSON (no pickle: nothing executable
is loaded from disk), keyed by the SHA-256 of the grammar text. `shipped_tables` returns them
when that key matches the grammar being used, and None otherwise (an edited grammar): the
caller then builds them from lark, as before. ``tests/engine/test_parser.py`` checks that the
shipped file matches the grammar; after changing the grammar, regenerate it with::

    .venv/bin/python -m afford.engine._tables
"""

from __future__ import annotations

import hashlib
import json
from pathlib import Path

from ._fastparse import Tables, tables

GRAMMAR_PATH = Path(__file__).with_name("grammar.lark")
TABLES_PATH = Path(__file__).with_name("grammar_tables.json")


def grammar_sha256(text: str) -> str:
    """The key of a grammar's tables: SHA-256 of its text (UTF-8)."""
    return hashlib.sha256(text.encode("utf-8")).hexdigest()


def tables_document(lark_parser, grammar_text: str) -> dict:
    """The JSON document of the tables of ``lark_parser`` (built from ``grammar_text``)."""
    import lark

    tb = tables(lark_parser)
    return {
        "grammar_sha256": grammar_sha256(grammar_text),
        "built_with": f"lark {lark.__version__}",
        "start": tb.start,
        "end": tb.end,
        "rules": [list(r) for r in tb.rules],
        "actions": tb.actions,
        "gotos": tb.gotos,
    }


def shipped_tables(grammar_text: str, path: Path = TABLES_PATH) -> Tables | None:
    """The shipped tables if they were built from ``grammar_text``, else None."""
    try:
        doc = json.loads(path.read_text(encoding="utf-8"))
    except (OSError, ValueError):
        return None
    if doc.get("grammar_sha256") != grammar_sha256(grammar_text):
        return None
    rules = [(size, origin, build, tuple(spliced)) for size, origin, build, spliced in doc["rules"]]
    return Tables(doc["actions"], doc["gotos"], doc["start"], doc["end"], rules)


def canonical_form(tb: Tables) -> tuple:
    """``tb`` with its states renumbered in breadth-first order from the start state.

    lark numbers the LALR states differently from one build to the next (set iteration order),
    so two builds of one grammar are compared in this form: equal for the same automaton.
    """
    order, number = [tb.start], {tb.start: 0}
    for state in order:  # grows while it is walked: breadth-first
        for sym in sorted(tb.actions[state]):
            target = tb.actions[state][sym]
            if target >= 0 and target not in number:
                number[target] = len(order)
                order.append(target)
    actions = [
        {sym: (number[a] if a >= 0 else a) for sym, a in sorted(tb.actions[s].items())}
        for s in order
    ]
    gotos = [
        {
            rule: {t: number[g] for t, g in sorted(per.items())}
            for rule, per in sorted(tb.gotos[s].items())
        }
        for s in order
    ]
    rules = [(size, origin, build, tuple(spliced)) for size, origin, build, spliced in tb.rules]
    return len(tb.actions), number[tb.end], actions, gotos, rules


def write_tables(path: Path = TABLES_PATH) -> None:
    """Build the tables from ``grammar.lark`` with lark and write them to ``path``."""
    from ._parser import parser

    doc = tables_document(parser(), GRAMMAR_PATH.read_text(encoding="utf-8"))
    path.write_text(json.dumps(doc, separators=(",", ":"), sort_keys=True) + "\n", "utf-8")


if __name__ == "__main__":
    write_tables()
    print(f"wrote {TABLES_PATH}")  # noqa: T201 (a command-line entry point)
