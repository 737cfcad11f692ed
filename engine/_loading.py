"""Reading a rule file and, first, what it includes; parsed trees cached by content.

`load_files` returns the files in post-order (includes before their includer, the root last),
each with the set of files it includes transitively (`SourceFile.closure`): which definition
may replace which (``override``) is decided from it. Parsed trees are immutable and cached by
(file, sha256 of its text), so a reload that changes one robot file re-parses only that file.
"""

from __future__ import annotations

import hashlib
import os
import threading
from collections import OrderedDict
from dataclasses import dataclass, field
from pathlib import Path

from . import _ast as syntax
from ._diagnostics import Diagnostic, RuleError, make_diagnostic
from ._parser import parse_rules


@dataclass
class SourceFile:
    """One rule file read for a check: text, tree and includes."""

    display: str
    key: Path
    text: str
    ast: syntax.RuleFile
    includes: list[Path] = field(default_factory=list)
    closure: set[Path] = field(default_factory=set)  # files it includes, transitively


def _display(path: Path) -> str:
    try:
        rel = os.path.relpath(path)
    except ValueError:
        return str(path)
    # relative inside the working folder (as users type it), absolute outside it
    return rel if not rel.startswith(".." + os.sep) else str(path)


def _read(path: Path, display: str, at: syntax.Span | None, lines, diags) -> str | None:
    try:
        raw = path.read_bytes()
    except OSError as exc:
        span = at or syntax.Span(display, 1, 1, 1, 1)
        why = exc.strerror or type(exc).__name__
        diags.append(
            make_diagnostic(
                span, "error", "include-not-found", f"cannot read `{display}`: {why}", lines
            )
        )
        return None
    try:
        return raw.decode("utf-8")
    except UnicodeDecodeError as exc:
        diags.append(
            Diagnostic(display, 1, 1, "error", "syntax-error", f"not UTF-8 text ({exc.reason})")
        )
        return None


_PARSED: OrderedDict[tuple[str, str], syntax.RuleFile] = OrderedDict()
_PARSED_MAX = 64
_PARSED_LOCK = threading.Lock()


def _parse_cached(text: str, display: str) -> syntax.RuleFile:
    """`parse_rules`, remembering the last few trees by (file, sha256 of the text).

    Trees are immutable, so a reload that changes one robot file re-parses only that file.
    """
    key = (display, hashlib.sha256(text.encode("utf-8")).hexdigest())
    with _PARSED_LOCK:
        hit = _PARSED.get(key)
        if hit is not None:
            _PARSED.move_to_end(key)
            return hit
    tree = parse_rules(text, display)
    with _PARSED_LOCK:
        _PARSED[key] = tree
        while len(_PARSED) > _PARSED_MAX:
            _PARSED.popitem(last=False)
    return tree


def load_files(root: Path | str, text: str | None, lines, diags) -> list[SourceFile]:
    """Files in post-order (includes before their includer), root last."""
    files: dict[Path, SourceFile] = {}
    order: list[SourceFile] = []
    root = Path(root)
    display = str(root) if text is not None else _display(root)
    _visit(files, order, lines, diags, root, display, text, None, [])
    return order


def _visit(
    files: dict[Path, SourceFile],
    order: list[SourceFile],
    lines,
    diags,
    path: Path,
    display: str,
    text: str | None,
    at: syntax.Span | None,
    stack: list[Path],
) -> SourceFile | None:
    """`load_files` one file and, first, what it includes (a function, not a closure that refers to
    itself: that cycle would keep every loaded tree alive until the cyclic collector runs)."""
    try:
        key = path.resolve() if text is None else path
    except (ValueError, OSError, RuntimeError) as exc:  # a NUL in the path, a symlink loop
        why = "the path holds a NUL character" if "\x00" in str(path) else str(exc)
        shown = display.replace("\x00", "\\0")
        span = at or syntax.Span(display, 1, 1, 1, 1)
        diags.append(
            make_diagnostic(
                span, "error", "include-not-found", f"cannot read `{shown}`: {why}", lines
            )
        )
        return None
    if key in stack:
        assert at is not None  # only an include (which has a span) closes a cycle
        chain = " -> ".join(files[k].display for k in stack[stack.index(key) :] if k in files)
        diags.append(
            make_diagnostic(
                at, "error", "include-cycle", f"include cycle: {chain} -> {display}", lines
            )
        )
        return None
    if key in files:
        return files[key]
    if text is None:
        text = _read(path, display, at, lines, diags)
        if text is None:
            return None
    lines[display] = text.splitlines()
    try:
        ast = _parse_cached(text, display)
    except RuleError as exc:
        diags.extend(exc.diagnostics)
        return None
    f = SourceFile(display, key, text, ast)
    files[key] = f
    for st in ast.statements:
        if isinstance(st, syntax.Include):
            inc = path.parent / st.path
            sub = _visit(
                files,
                order,
                lines,
                diags,
                inc,
                os.path.normpath(str(Path(display).parent / st.path)),
                None,
                st.span,
                [*stack, key],
            )
            if sub is not None:
                f.includes.append(sub.key)
                f.closure |= {sub.key} | sub.closure
    order.append(f)
    return f
