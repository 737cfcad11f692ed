"""YAML with line numbers: mappings and lists that remember where each key and item was written.

``load_marked(text, file)`` composes the document with PyYAML's safe loader and builds plain
Python values, except that a mapping is a :class:`MarkedDict` (``.line`` and ``.lines[key]``) and
a list a :class:`MarkedList` (``.line`` and ``.lines[index]``), all 1-based. Duplicate keys, which
PyYAML silently resolves to the last one, are an error here.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from pathlib import Path
from typing import Any

import yaml

from ._errors import ExpectationError

__all__ = ["MarkedDict", "MarkedList", "did_you_mean", "load_marked"]


class MarkedDict(dict):
    """A mapping read from YAML: ``line`` of the mapping, ``lines[key]`` of each key."""

    line: int
    lines: dict[Any, int]


class MarkedList(list):
    """A list read from YAML: ``line`` of the list, ``lines[i]`` of each item."""

    line: int
    lines: list[int]


def did_you_mean(word: str, choices: Iterable[str]) -> str:
    """``"; did you mean `x`?"`` for the closest choice, or ``""``."""
    close = difflib.get_close_matches(str(word), list(choices), n=1, cutoff=0.6)
    return f"; did you mean `{close[0]}`?" if close else ""


def _convert(loader: yaml.SafeLoader, node: yaml.Node, file: Path) -> Any:
    if isinstance(node, yaml.MappingNode):
        out = MarkedDict()
        out.line, out.lines = node.start_mark.line + 1, {}
        for key_node, value_node in node.value:
            key = _convert(loader, key_node, file)
            line = key_node.start_mark.line + 1
            if isinstance(key, (dict, list)):
                raise ExpectationError(file, line, None, "a mapping key must be a plain word")
            if key in out:
                raise ExpectationError(
                    file, line, str(key), f"duplicate key (first on line {out.lines[key]})"
                )
            out[key] = _convert(loader, value_node, file)
            out.lines[key] = line
        return out
    if isinstance(node, yaml.SequenceNode):
        items = MarkedList(_convert(loader, item, file) for item in node.value)
        items.line = node.start_mark.line + 1
        items.lines = [item.start_mark.line + 1 for item in node.value]
        return items
    return loader.construct_object(node, deep=True)


def load_marked(text: str, file: Path) -> Any:
    """Parse one YAML document into marked values; syntax errors name ``file:line``."""
    try:
        loader = yaml.SafeLoader(text)  # checks the characters first
    except yaml.reader.ReaderError as exc:  # a control character, e.g. NUL
        at = text.count("\n", 0, exc.position) + 1
        raise ExpectationError(
            file, at, None, f"character #x{exc.character:04x} is not allowed in YAML"
        ) from None
    try:
        node = loader.get_single_node()
        return None if node is None else _convert(loader, node, file)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = mark.line + 1 if mark is not None else None
        what = exc.problem or exc.context or "invalid YAML"
        raise ExpectationError(file, line, None, f"YAML syntax: {what}") from None
    except yaml.YAMLError as exc:  # e.g. a document with several parts, bad characters
        raise ExpectationError(file, None, None, f"YAML: {str(exc).splitlines()[0]}") from None
    finally:
        loader.dispose()
