"""`format_rules`: canonical, idempotent, meaning-preserving, comment-preserving."""

from __future__ import annotations

import pytest
from afford.engine import RuleError, format_rules, parse_rules
from afford.engine import _ast as A
from afford.engine._format import expr_text
from engine_helpers import RULES
from hypothesis import given, settings
from hypothesis import strategies as st

SHIPPED = [
    RULES / "table1.aff",
    RULES / "whole_body.aff",
    RULES / "ontology.aff",
    *sorted(RULES.glob("robots/*.aff")),
]


@pytest.mark.parametrize("path", SHIPPED, ids=lambda p: p.name)
def test_shipped_files_are_canonical(path):
    text = path.read_text()
    assert format_rules(text) == text


def test_canonical_layout():
    src = (
        "const  a=1 cm#note\n\n\n"
        'robot t{hands=l:"x",r:"y" span=(2*a)}\n'
        "affordance   A is B{plane:area>=1 m^2 and (not free_standing)\n"
        "validate 1b on plane:push along - normal,resistance<=4 N confidence prior=0.4}"
    )
    assert format_rules(src) == (
        "const a = 1 cm  #note\n"
        "\n"
        "robot t {\n"
        '  hands = l: "x", r: "y"\n'
        "  span = 2 * a\n"
        "}\n"
        "affordance A is B {\n"
        "  plane: area >= 1 m^2 and not free_standing\n"
        "  validate 1b on plane: push along -normal, resistance <= 4 N\n"
        "  confidence prior = 0.4\n"
        "}\n"
    )


def test_comments_are_kept_and_moved_out_of_conditions():
    src = (
        "# head\n"
        "affordance A is B {  # opener\n"
        "  # before the clause\n"
        "  plane: area >= 1 m^2  # same line\n"
        "    and area <= 2 m^2  # inside\n"
        "  # before the end\n"
        "}  # closer\n"
        "# tail\n"
    )
    out = format_rules(src)
    for c in [
        "# head",
        "# opener",
        "# before the clause",
        "# same line",
        "# inside",
        "# before the end",
        "# closer",
        "# tail",
    ]:
        assert c in out
    assert "  plane: area >= 1 m^2 and area <= 2 m^2  # inside\n" in out
    assert format_rules(out) == out


def test_long_conditions_wrap_at_top_level_and():
    cond = " and ".join(f"extent_major >= {i} cm" for i in range(1, 9))
    out = format_rules(f"affordance A is B {{ plane: {cond} }}")
    lines = out.splitlines()
    assert lines[1].startswith("  plane: extent_major >= 1 cm")
    assert all(ln.startswith("      and ") for ln in lines[2:-1])
    assert parse_rules(out) == parse_rules(f"affordance A is B {{ plane: {cond} }}")


def test_parentheses_kept_where_needed():
    assert expr_text(parse_rules("const x = (a - b) - c").statements[0].expr) == "a - b - c"
    for text in [
        "a - (b - c)",
        "a / (b * c)",
        "-(a + b)",
        "(a or b) and c",
        "not (a and b)",
        "a and (b and c)",
        "(a + b) * c",
    ]:
        tree = parse_rules(f"const x = {text}").statements[0].expr
        assert expr_text(tree) == text
    assert expr_text(parse_rules("const x = ((a)) + (b * c)").statements[0].expr) == "a + b * c"


def test_syntax_error_is_rule_error():
    with pytest.raises(RuleError):
        format_rules("const = 3")


# ---- property tests: random trees -> text -> fmt ---------------------------------------------

names = st.sampled_from(["a", "area", "radius", "x_1", "normal", "up"])
numbers = st.builds(
    lambda v, u: A.Number(float(v), str(v), u),
    st.integers(0, 500),
    st.sampled_from([None, "m", "cm", "m^2", "deg", "N"]),
)
atoms = st.one_of(
    names.map(A.Name),
    numbers,
    st.builds(A.Attr, st.just("robot"), names),
    st.booleans().map(A.Bool),
)


def _extend(children):
    return st.one_of(
        st.builds(A.BinOp, st.sampled_from("+-*/"), children, children),
        st.builds(A.Neg, children),
        st.builds(A.Compare, st.sampled_from([">=", "<=", ">", "<"]), children, children),
        st.builds(A.InRange, children, children, children),
        st.builds(
            A.Direction, st.sampled_from(["aligned", "perpendicular"]), children, children, children
        ),
        st.builds(A.Not, children),
        st.builds(A.Logic, st.sampled_from(["and", "or"]), children, children),
        st.builds(
            lambda f, xs: A.Call(f, tuple(xs)),
            st.sampled_from(["min", "max"]),
            st.lists(children, min_size=1, max_size=3),
        ),
    )


exprs = st.recursive(atoms, _extend, max_leaves=12)
comments = st.sampled_from(["", "  # c", "  # λ ϑ", ""])


def _file(es, cs):
    parts = []
    for i, (e, c) in enumerate(zip(es, cs, strict=False)):
        if i % 2:
            parts.append(f"const k{i} = {expr_text(e)}{c}")
        else:
            parts.append(
                f"affordance A{i} is B {{{c}\n  plane: {expr_text(e)}{c}\n"
                f"  validate 1b: push along up, resistance <= {i} N\n}}"
            )
    return "\n".join(parts) + "\n"


@settings(max_examples=150, deadline=None)
@given(st.lists(exprs, min_size=1, max_size=4), st.lists(comments, min_size=4, max_size=4))
def test_fmt_idempotent_and_meaning_preserving(es, cs):
    text = _file(es, cs)
    tree = parse_rules(text)
    once = format_rules(text)
    assert parse_rules(once) == tree
    assert format_rules(once) == once
    for c in cs[: len(es)]:
        if c:
            assert once.count(c.strip()) >= 1


@settings(max_examples=100, deadline=None)
@given(
    st.lists(exprs, min_size=1, max_size=3),
    st.lists(comments, min_size=3, max_size=3),
    st.lists(st.sampled_from([" ", "  ", "\n", "\n\n\n", "\t"]), min_size=40, max_size=40),
)
def test_fmt_ignores_whitespace(es, cs, seps):
    canonical = format_rules(_file(es, cs))
    # re-space the canonical text at token boundaries that allow it (outside comments)
    out, k = [], 0
    for line in canonical.splitlines():
        if "#" in line:
            out.append(line)
            continue
        words = line.split(" ")
        rebuilt = words[0]
        for w in words[1:]:
            rebuilt += seps[k % len(seps)].replace("\n", " ") + w
            k += 1
        out.append(rebuilt)
    assert format_rules("\n".join(out) + "\n") == canonical
