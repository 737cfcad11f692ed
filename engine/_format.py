"""Canonical text of rule files (``afford rules fmt``) and of single expressions.

Layout: two-space indentation, one item per line, single spaces around operators, minimal
parentheses (kept where precedence or grouping needs them), numbers as written. Comments are
kept: a comment on the line of an item stays after it; others go on their own line before the next
item (a comment inside a multi-line condition moves before that condition). Blank lines between
items are kept (at most one). `format_rules(format_rules(t)) == format_rules(t)`, and the parsed
tree is unchanged (spans aside).
"""

from __future__ import annotations

from . import _ast as syntax

MAX_WIDTH = 100

_LEVEL = {"or": 1, "and": 2, "+": 5, "-": 5, "*": 6, "/": 6}


def _level(e: syntax.Expr) -> int:
    if isinstance(e, syntax.Logic):
        return _LEVEL[e.op]
    if isinstance(e, syntax.Not):
        return 3
    if isinstance(e, syntax.Compare | syntax.InRange | syntax.Direction):
        return 4
    if isinstance(e, syntax.BinOp):
        return _LEVEL[e.op]
    if isinstance(e, syntax.Neg):
        return 7
    return 8


def _wrap(e: syntax.Expr, min_level: int) -> str:
    text = expr_text(e)
    return f"({text})" if _level(e) < min_level else text


def expr_text(e: syntax.Expr) -> str:
    """Canonical one-line text of an expression."""
    if isinstance(e, syntax.Number):
        return e.text if e.unit is None else f"{e.text} {e.unit}"
    if isinstance(e, syntax.Bool):
        return "true" if e.value else "false"
    if isinstance(e, syntax.Name):
        return e.name
    if isinstance(e, syntax.Attr):
        return f"{e.obj}.{e.name}"
    if isinstance(e, syntax.Call):
        return f"{e.func}({', '.join(expr_text(a) for a in e.args)})"
    if isinstance(e, syntax.Neg):
        return "-" + _wrap(e.operand, 7)
    if isinstance(e, syntax.BinOp | syntax.Logic):
        lvl = _level(e)
        return f"{_wrap(e.left, lvl)} {e.op} {_wrap(e.right, lvl + 1)}"
    if isinstance(e, syntax.Not):
        return "not " + _wrap(e.operand, 3)
    if isinstance(e, syntax.Compare):
        return f"{_wrap(e.left, 5)} {e.op} {_wrap(e.right, 5)}"
    if isinstance(e, syntax.InRange):
        return f"{_wrap(e.value, 5)} in [{_wrap(e.lo, 5)}, {_wrap(e.hi, 5)}]"
    if isinstance(e, syntax.Direction):
        return f"{_wrap(e.vector, 5)} {e.rel} {_wrap(e.direction, 5)} within {_wrap(e.tol, 5)}"
    raise TypeError(f"not an expression: {e!r}")


def _split_top(e: syntax.Expr) -> tuple[str, list[syntax.Expr]] | None:
    """A long condition's top-level operands, for wrapping: ``a and b and c`` -> [a, b, c]."""
    if not isinstance(e, syntax.Logic):
        return None
    op, parts = e.op, []
    node: syntax.Expr = e
    while isinstance(node, syntax.Logic) and node.op == op:
        parts.append(node.right)
        node = node.left
    parts.append(node)
    return op, parts[::-1]


def _cond_lines(prefix: str, e: syntax.Expr, indent: str) -> list[str]:
    one = indent + prefix + expr_text(e)
    split = _split_top(e)
    if len(one) <= MAX_WIDTH or split is None:
        return [one]
    op, parts = split
    lvl = _LEVEL[op]
    texts = [_wrap(p, lvl) if i == 0 else _wrap(p, lvl + 1) for i, p in enumerate(parts)]
    lines = [indent + prefix + texts[0]]
    cont = indent + "    "
    lines += [f"{cont}{op} {t}" for t in texts[1:]]
    return lines


def _comments(text: str) -> list[tuple[int, str]]:
    """(line, text) of every ``#`` comment, skipping ``#`` inside strings."""
    out = []
    for lineno, line in enumerate(text.splitlines(), 1):
        in_str = False
        for i, ch in enumerate(line):
            if ch == '"':
                in_str = not in_str
            elif ch == "#" and not in_str:
                out.append((lineno, line[i:].rstrip()))
                break
    return out


class _Writer:
    def __init__(self, text: str) -> None:
        self.pending = _comments(text)
        self.out: list[str] = []
        self.last_line = 0  # last source line emitted

    def _gap(self, line: int) -> None:
        if self.out and line > self.last_line + 1 and self.out[-1] != "" and not self._opened():
            self.out.append("")

    def _opened(self) -> bool:
        return bool(self.out) and self.out[-1].endswith("{")

    def leading(self, upto: int, indent: str) -> None:
        """Emit comments on lines before ``upto`` (they precede the next item)."""
        while self.pending and self.pending[0][0] < upto:
            line, text = self.pending.pop(0)
            self._gap(line)
            self.out.append(indent + text)
            self.last_line = line

    def unit(
        self, lines: list[str], start: int, end: int, indent: str, *, gap: bool = True
    ) -> None:
        """Emit one item spanning source lines ``start..end``, with its trailing comment."""
        self.leading(end, indent)  # comments inside a multi-line item move before it
        if gap:
            self._gap(start)
        trailing = None
        if self.pending and self.pending[0][0] == end:
            trailing = self.pending.pop(0)[1]
        self.out.extend(lines)
        if trailing is not None:
            self.out[-1] = f"{self.out[-1]}  {trailing}"
        self.last_line = max(end, start)


def _robot_value(item: syntax.RobotItem) -> str:
    value = item.value
    if isinstance(value, str):  # kind "string"
        return f'"{value}"'
    if isinstance(value, tuple):  # kind "list"
        return ", ".join(f'{k}: "{v}"' for k, v in value)
    return expr_text(value)


def _confidence(c: syntax.Confidence) -> str:
    return "confidence " + ", ".join(f"{i.key} = {i.text}" for i in c.items)


def _validate(v: syntax.Validate) -> str:
    on = f" on {', '.join(v.shapes)}" if v.shapes else ""
    along = f" along {expr_text(v.along)}" if v.along is not None else ""
    return (
        f"validate {v.strategy}{on}: {' and '.join(v.action)}{along}, "
        f"{v.measure} {v.op} {expr_text(v.threshold)}"
    )


def format_file(rf: syntax.RuleFile, text: str) -> str:
    """Canonical text of a parsed file (``text`` is its source, for comments and blank lines)."""
    w = _Writer(text)
    for st in rf.statements:
        s = st.span
        if isinstance(st, syntax.Include):
            w.unit([f'include "{st.path}"'], s.line, s.end_line, "")
        elif isinstance(st, syntax.Const | syntax.Override):
            kw = "const" if isinstance(st, syntax.Const) else "override"
            w.unit([f"{kw} {st.name} = {expr_text(st.expr)}"], s.line, s.end_line, "")
        elif isinstance(st, syntax.Confidence):
            w.unit([_confidence(st)], s.line, s.end_line, "")
        elif isinstance(st, syntax.Robot):
            _block(
                w,
                f"robot {st.name} {{",
                s,
                [([f"{it.name} = {_robot_value(it)}"], it.span) for it in st.items],
            )
        elif isinstance(st, syntax.ClassDecl):
            head = f"class {st.name}" + (f" is {st.parent}" if st.parent else "")
            if st.attrs is None:
                w.unit([head], s.line, s.end_line, "")
            else:
                _block(w, head + " {", s, [([f"{a.name} = {a.text}"], a.span) for a in st.attrs])
        elif isinstance(st, syntax.Affordance):
            items = []
            for it in st.items:
                if isinstance(it, syntax.Clause):
                    items.append((_cond_lines(f"{it.shape}: ", it.cond, "  "), it.span))
                elif isinstance(it, syntax.Validate):
                    items.append((["  " + _validate(it)], it.span))
                else:
                    items.append((["  " + _confidence(it)], it.span))
            keyword = "override affordance" if st.replaces else "affordance"
            _block(w, f"{keyword} {st.name} is {st.parent} {{", s, items, pre_indented=True)
        elif isinstance(st, syntax.DropAffordance):
            w.unit([f"drop affordance {st.name}"], s.line, s.end_line, "")
    w.leading(10**9, "")
    out = "\n".join(w.out).rstrip("\n")
    return out + "\n" if out else ""


def _block(w: _Writer, head: str, s: syntax.Span, items, *, pre_indented: bool = False) -> None:
    if not items and s.line == s.end_line:
        w.unit([head + "}"], s.line, s.end_line, "")
        return
    w.unit([head], s.line, s.line, "")
    for lines, span in items:
        lines = lines if pre_indented else ["  " + ln for ln in lines]
        w.unit(lines, span.line, span.end_line, "  ")
    w.unit(["}"], s.end_line, s.end_line, "  ", gap=False)
