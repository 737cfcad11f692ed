"""Grammar: every construct parses to the expected tree; syntax errors are exact and clean."""

from __future__ import annotations

import pytest
from afford.engine import RuleError, parse_rules
from afford.engine import _ast as A
from afford.engine._parser import GRAMMAR_PATH
from hypothesis import given, settings
from hypothesis import strategies as st


def one(text: str):
    return parse_rules(text, "t.aff").statements


def expr(text: str):
    (c,) = one(f"const x = {text}")
    return c.expr


def test_every_statement_kind():
    st_ = one(
        'include "base.aff"\n'
        "const a = 3 cm\n"
        "override b = 2 * a\n"
        'robot t { urdf = "u.urdf"  hands = left: "l", right: "r"  span = 12 cm }\n'
        "class Root\n"
        'class Kid is Root { hands = 2 label = "kid" }\n'
        "confidence prior = 0.5, validated = 0.9\n"
        "affordance Kid is Root {\n"
        "  plane: area >= 1 m^2\n"
        "  cylinder: radius in [1 cm, 5 cm]\n"
        "  sphere: true\n"
        "  validate 1b on plane, sphere: push along -normal, resistance <= 40 N\n"
        "  validate 2b: grasp and lift, resistance <= 10 N\n"
        "  confidence prior = 0.4\n"
        "}\n"
    )
    kinds = [type(s).__name__ for s in st_]
    assert kinds == [
        "Include",
        "Const",
        "Override",
        "Robot",
        "ClassDecl",
        "ClassDecl",
        "Confidence",
        "Affordance",
    ]
    robot = st_[3]
    assert [(i.name, i.kind) for i in robot.items] == [
        ("urdf", "string"),
        ("hands", "list"),
        ("span", "expr"),
    ]
    assert robot.items[1].value == (("left", "l"), ("right", "r"))
    assert st_[4] == A.ClassDecl("Root", None, None)
    assert st_[5].attrs == (A.ClassAttr("hands", 2.0, "2"), A.ClassAttr("label", "kid", '"kid"'))
    aff = st_[7]
    v1, v2 = aff.items[3], aff.items[4]
    assert v1.shapes == ("plane", "sphere") and v1.action == ("push",)
    assert v1.along == A.Neg(A.Name("normal")) and (v1.measure, v1.op) == ("resistance", "<=")
    assert v2.shapes is None and v2.action == ("grasp", "lift") and v2.along is None
    assert aff.items[5] == A.Confidence((A.ConfItem("prior", 0.4, "0.4"),))


def test_precedence_and_associativity():
    assert expr("1 - 2 - 3") == A.BinOp(
        "-", A.BinOp("-", A.Number(1, "1", None), A.Number(2, "2", None)), A.Number(3, "3", None)
    )
    assert expr("1 + 2 * 3") == A.BinOp(
        "+", A.Number(1, "1", None), A.BinOp("*", A.Number(2, "2", None), A.Number(3, "3", None))
    )
    e = expr("a or b and not c")
    assert e == A.Logic("or", A.Name("a"), A.Logic("and", A.Name("b"), A.Not(A.Name("c"))))
    e = expr("-x * 2")
    assert e == A.BinOp("*", A.Neg(A.Name("x")), A.Number(2, "2", None))


def test_condition_forms():
    assert expr("area >= 1 m^2") == A.Compare(">=", A.Name("area"), A.Number(1, "1", "m^2"))
    assert expr("r in [1 cm, robot.span / 2]") == A.InRange(
        A.Name("r"),
        A.Number(1, "1", "cm"),
        A.BinOp("/", A.Attr("robot", "span"), A.Number(2, "2", None)),
    )
    assert expr("normal perpendicular -up within 15 deg") == A.Direction(
        "perpendicular", A.Name("normal"), A.Neg(A.Name("up")), A.Number(15, "15", "deg")
    )
    assert expr("max(1 m, x, 2 cm)") == A.Call(
        "max", (A.Number(1, "1", "m"), A.Name("x"), A.Number(2, "2", "cm"))
    )
    assert expr("(true)") == A.Bool(True)
    assert expr(".5e1 mm").value == 5.0


@pytest.mark.parametrize(
    "unit", ["m", "cm", "mm", "m^2", "cm^2", "mm^2", "deg", "rad", "N", "kg", "s"]
)
def test_units(unit):
    assert expr(f"2 {unit}") == A.Number(2, "2", unit)


def test_spans_are_one_based_and_cover_the_node():
    (c,) = parse_rules("\n  const abc = 1 m + 2 m", "t.aff").statements
    assert (c.span.line, c.span.col, c.span.end_col) == (2, 3, 24)
    assert (c.name_span.col, c.name_span.end_col) == (9, 12)
    assert (c.expr.span.col, c.expr.right.span.col) == (15, 21)


def test_keywords_are_reserved():
    # unfinished `const x =` must not swallow the next line's keyword as a name
    with pytest.raises(RuleError) as exc:
        parse_rules("const x =\naffordance A is B {}", "t.aff")
    assert exc.value.diagnostics[0].header == (
        "t.aff:2:1: error[syntax-error]: unexpected `affordance`; expected `(`, `-`, `false`, "
        "`not`, `robot`, `true`, a name or a number"
    )
    # a keyword prefix is still a name
    assert one("const aligned_x = 1")[0].name == "aligned_x"


SYNTAX = [
    (
        "const x = 5 ft",
        "t.aff:1:13: error[syntax-error]: unknown unit `ft` (units: m, cm, mm, "
        "m^2, cm^2, mm^2, deg, rad, N, kg, s)",
    ),
    (
        "const x = 5 degs",
        "t.aff:1:13: error[syntax-error]: unknown unit `degs`; did you mean "
        "`deg`? (units: m, cm, mm, m^2, cm^2, mm^2, deg, rad, N, kg, s)",
    ),
    (
        "robot a { x = @ }",
        "t.aff:1:15: error[syntax-error]: unexpected character `@`; expected "
        "`(`, `-`, `false`, `not`, `robot`, `true`, a name, a number or a string",
    ),
    (
        'const x = "abc',
        "t.aff:1:11: error[syntax-error]: unterminated string (strings end on the same line)",
    ),
    ("class", "t.aff:1:6: error[syntax-error]: unexpected end of file; expected a name"),
    (
        "affordance A is B { plane area }",
        "t.aff:1:27: error[syntax-error]: unexpected `area`; expected `:`",
    ),
    (
        "affordance A is B { validate : push, r >= 1 N }",
        "t.aff:1:30: error[syntax-error]: "
        "unexpected `:`; expected a validation strategy (1a, 1b, 2a, 2b or 3)",
    ),
    (
        "const x = 1 < 2 < 3",
        "t.aff:1:17: error[syntax-error]: unexpected `<`; expected `+`, "
        "`-`, `affordance`, `and`, `class`, `confidence`, `const`, `drop`, `include`, `or`, "
        "`override`, `robot` or end of file",
    ),
]


@pytest.mark.parametrize(("text", "header"), SYNTAX)
def test_syntax_errors(text, header):
    with pytest.raises(RuleError) as exc:
        parse_rules(text, "t.aff")
    (d,) = exc.value.diagnostics
    assert d.header == header
    lines = str(d).splitlines()
    assert len(lines) == 3 and lines[2].index("^") == 4 + d.col - 1


def test_diagnostic_str_has_source_and_caret():
    with pytest.raises(RuleError) as exc:
        parse_rules("const x = 5 ft", "t.aff")
    assert str(exc.value.diagnostics[0]).splitlines()[1:] == [
        "    const x = 5 ft",
        "                ^^",
    ]


def test_grammar_is_conflict_free_in_strict_mode():
    pytest.importorskip("interegular", reason="lark strict mode needs interegular")
    from lark import Lark

    Lark(GRAMMAR_PATH.read_text(), parser="lalr", strict=True)


def test_grammar_ships_as_package_data():
    import tomllib
    from engine_helpers import REPO

    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert "*.lark" in cfg["tool"]["setuptools"]["package-data"]["afford.engine"]
    assert GRAMMAR_PATH.is_file()


@settings(max_examples=300, deadline=None)
@given(st.binary(max_size=200))
def test_random_bytes_only_raise_rule_error(data):
    text = data.decode("utf-8", errors="replace")
    try:
        parse_rules(text, "fuzz.aff")
    except RuleError as exc:
        assert exc.diagnostics and exc.diagnostics[0].code == "syntax-error"


_TOKENS = [
    "const",
    "affordance",
    "robot",
    "class",
    "is",
    "{",
    "}",
    "(",
    ")",
    "[",
    "]",
    ",",
    ":",
    "=",
    "x",
    "area",
    "1",
    "2.5",
    "cm",
    "m^2",
    "deg",
    ">=",
    "<",
    "and",
    "or",
    "not",
    "in",
    "within",
    "aligned",
    "plane",
    "validate",
    "1a",
    "push",
    "along",
    "-",
    "*",
    "/",
    "+",
    '"s"',
    "#c\n",
    "\n",
    "override",
    "include",
    "confidence",
    "robot.x",
    ".",
]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(_TOKENS), max_size=30))
def test_random_token_soup_only_raises_rule_error(tokens):
    from afford.engine import check_rules_text

    text = " ".join(tokens)
    try:
        parse_rules(text, "fuzz.aff")
    except RuleError:
        return
    check_rules_text(text, "fuzz.aff")  # the checker must not crash on any parsed tree either


# ---- the fast parser (custom lexer + tree built during the parse) vs the reference one --------


def _dump(x):
    """Every field, spans included (node equality ignores spans)."""
    import dataclasses

    if dataclasses.is_dataclass(x):
        fields = dataclasses.fields(x)
        return (type(x).__name__, *((f.name, _dump(getattr(x, f.name))) for f in fields))
    if isinstance(x, tuple):
        return tuple(_dump(i) for i in x)
    return (type(x).__name__, x)


def _fast_and_reference(text: str):
    from afford.engine._parser import _parse_fast, _parse_reference

    fast = _parse_fast(text, "t.aff")
    try:
        ref = _parse_reference(text, "t.aff").statements
    except RuleError:
        ref = None
    return fast, ref


def _agree(text: str) -> None:
    fast, ref = _fast_and_reference(text)
    if fast is None:  # the reference parser decides (and parse_rules uses it)
        return
    assert ref is not None, f"fast parser accepted what the reference rejects: {text!r}"
    assert _dump(fast) == _dump(ref), text


def test_fast_parser_reads_the_shipped_rules_exactly():
    from engine_helpers import RULES

    texts = [p.read_text(encoding="utf-8") for p in sorted(RULES.rglob("*.aff"))]
    assert len(texts) >= 3
    texts.append(
        'robot r { s = 2 * 3 m  l = a: "x", b: "y" }\nclass K is L { hands = 2 }\n'
        "affordance A is K {\n  plane: ((area)) >= (1 m^2) and not (x.y or f(1, (2)))\n"
        "  sphere: radius in [(1 cm), 2cm] # c\n  validate 1b on plane, sphere: push along\n"
        "    -(normal), resistance <= 40 N\n  confidence prior = 0.5, refuted = 0.1\n}\n"
    )
    for text in texts:
        fast, ref = _fast_and_reference(text)
        assert fast is not None  # the fast path is taken, not the fallback
        assert _dump(fast) == _dump(ref)


def test_fast_parser_falls_back_where_the_contextual_lexer_differs():
    from afford.engine._parser import _parse_fast

    # after a class attribute's number the contextual lexer reads `m` as a name, not a unit
    text = 'class C { hands = 2 m = "x" }'
    assert _parse_fast(text, "t.aff") is None
    (c,) = one(text)
    assert [a.name for a in c.attrs] == ["hands", "m"]


_NAMES = ["x", "area", "andy", "inx", "notable", "m", "s", "N", "cm", "up", "robot_x", "ona"]
_ATOMS = st.sampled_from(
    [
        *_NAMES,
        "3",
        "3 cm",
        "3cm",
        ".5e1 mm",
        "2 m^2",
        "1\n m",
        "2 #c\n deg",
        "robot.x",
        "true",
        "false",
        "f(1, x)",
        "g()",
        "r.s",
        "3 m^3",
        "1 mx",
    ]
)


def _expressions():
    def extend(inner):
        binary = st.tuples(
            inner, st.sampled_from(["+", "-", "*", "/", ">=", "<", "and", "or"]), inner
        )
        return st.one_of(
            binary.map(" ".join),
            inner.map(lambda e: f"({e})"),
            inner.map(lambda e: f"-{e}"),
            inner.map(lambda e: f"not {e}"),
            st.tuples(inner, inner, inner).map(lambda t: f"{t[0]} in [{t[1]}, {t[2]}]"),
            st.tuples(inner, st.sampled_from(["aligned", "perpendicular"]), inner, inner).map(
                lambda t: f"{t[0]} {t[1]} {t[2]} within {t[3]}"
            ),
        )

    return st.recursive(_ATOMS, extend, max_leaves=8)


_STATEMENTS = st.one_of(
    _expressions().map(lambda e: f"const c = {e}"),
    _expressions().map(lambda e: f"override c = {e}"),
    _expressions().map(lambda e: f'robot r {{ a = {e}  u = "x"  h = l: "a", r: "b" }}'),
    st.tuples(_expressions(), _expressions()).map(
        lambda t: (
            f"affordance A is B {{\n plane: {t[0]}\n"
            f" validate 1a on plane, sphere: push along -normal, resistance >= {t[1]}\n}}"
        )
    ),
    st.sampled_from(
        [
            'include "b.aff"',
            "class C",
            'class C is D { hands = 2 label = "x" }',
            "confidence prior = 0.5, validated = 0.9",
            "validate 1a: push, resistance >= 1 N",
        ]
    ),
)


@settings(max_examples=300, deadline=None)
@given(st.lists(_STATEMENTS, min_size=1, max_size=4), st.sampled_from(["\n", " ", "\n# c\n"]))
def test_fast_parser_agrees_with_reference_on_random_programs(statements, sep):
    _agree(sep.join(statements))


_SOUP = [*_TOKENS, "andy", "inx", "3m", "m", "s", ".5", "x.5", "1b", "2a", "#", "", "\t"]


@settings(max_examples=300, deadline=None)
@given(st.lists(st.sampled_from(_SOUP), max_size=30), st.sampled_from([" ", "", "\n"]))
def test_fast_parser_agrees_with_reference_on_token_soup(tokens, sep):
    _agree(sep.join(tokens))


def test_fast_lexer_knows_every_literal_terminal_of_the_grammar():
    from afford.engine._parser import _KEYWORDS, _PUNCT, parser

    literals = {t.name: t.pattern.value for t in parser().terminals if t.pattern.type == "str"}
    mine = {v: k for k, v in _KEYWORDS.items()} | {v: k for k, v in _PUNCT.items()}
    assert mine == literals


def test_shipped_lalr_tables_match_the_grammar():
    """``grammar_tables.json`` is built from this grammar (regenerate it after an edit:
    ``.venv/bin/python -m afford.engine._tables``) and is the automaton lark builds."""
    from afford.engine._fastparse import tables
    from afford.engine._parser import parser
    from afford.engine._tables import canonical_form, shipped_tables

    shipped = shipped_tables(GRAMMAR_PATH.read_text(encoding="utf-8"))
    assert shipped is not None, "grammar_tables.json is stale: python -m afford.engine._tables"
    assert canonical_form(shipped) == canonical_form(tables(parser()))
    import tomllib
    from engine_helpers import REPO

    cfg = tomllib.loads((REPO / "pyproject.toml").read_text())
    assert "grammar_tables.json" in cfg["tool"]["setuptools"]["package-data"]["afford.engine"]


def test_tables_of_another_grammar_are_not_used():
    from afford.engine._tables import shipped_tables

    assert shipped_tables(GRAMMAR_PATH.read_text(encoding="utf-8") + "\n// edited\n") is None


def test_a_fresh_process_loads_rules_without_building_lark_tables():
    import subprocess
    import sys

    code = (
        "import sys\n"
        "from afford.engine import load_rules\n"
        "from afford.resources import builtin_rules\n"
        "load_rules(builtin_rules('robots/talos.aff'))\n"
        "assert 'lark' not in sys.modules, 'the reference parser (lark) was needed'\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert proc.returncode == 0, proc.stderr
