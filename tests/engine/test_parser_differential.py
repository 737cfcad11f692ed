"""The fast parser (`afford.engine._fastparse`) against lark's reference parser.

Equal trees *and* equal spans on every shipped rule file, on a few hundred generated files (the
bench generator, re-spaced at random with blanks, newlines and comments) and on broken variants of
them; the fast lexer's tokens against lark's contextual lexer's.
"""

from __future__ import annotations

import dataclasses
import importlib.util
import itertools
import random

import pytest
from afford.engine import RuleError
from afford.engine import _ast as A
from afford.engine._fastparse import tokenize
from afford.engine._parser import _parse_fast, _parse_reference, parser
from engine_helpers import REPO, RULES


def _bench_module():
    spec = importlib.util.spec_from_file_location("bench_rules", REPO / "bench" / "rules.py")
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


rule_file = _bench_module().rule_file


def _dump(x):
    """Every field, spans included (node equality ignores spans)."""
    if dataclasses.is_dataclass(x):
        fields = dataclasses.fields(x)
        return (type(x).__name__, *((f.name, _dump(getattr(x, f.name))) for f in fields))
    if isinstance(x, tuple):
        return (type(x).__name__, *(_dump(i) for i in x))
    return (type(x).__name__, x)


def _reference(text: str):
    try:
        return _parse_reference(text, "t.aff").statements
    except RuleError:
        return None


def _lark_tokens(text: str):
    """The tokens lark's contextual lexer gives the parser (``Lark.lex`` has no parser state)."""
    return list(parser().parse_interactive(text).iter_parse())


def _same(text: str, *, fast_must_accept: bool) -> None:
    fast = _parse_fast(text, "t.aff")
    ref = _reference(text)
    if fast is None:
        assert not fast_must_accept, f"fast path fell back on a valid file:\n{text}"
        return
    assert ref is not None, f"fast parser accepted what the reference rejects:\n{text}"
    assert _dump(fast) == _dump(ref), text


# separators between tokens; "" only next to these (never glues two words or a number and a dot)
_GLUE = {"LPAR", "RPAR", "LSQB", "RSQB", "COMMA", "COLON", "LBRACE", "RBRACE", "PLUS", "STAR"}
_SEPS = [" ", " ", " ", "  ", "\n", "\t", " # note\n", "\n\n   ", "#\n", " \r\n"]


def _respaced(text: str, rng: random.Random) -> str:
    """``text`` with its tokens kept and the blanks and comments between them drawn at random."""
    toks = _lark_tokens(text)
    out = [toks[0].value]
    for prev, tok in itertools.pairwise(toks):
        if (prev.type in _GLUE or tok.type in _GLUE) and rng.random() < 0.3:
            sep = ""
        else:
            sep = rng.choice(_SEPS)
        out += [sep, tok.value]
    return rng.choice(["", "\n", "# head\n"]) + "".join(out) + rng.choice(["", "\n", " # end"])


def test_shipped_rules_parse_identically():
    texts = [p.read_text(encoding="utf-8") for p in sorted(RULES.rglob("*.aff"))]
    assert len(texts) >= 3
    for text in texts:
        _same(text, fast_must_accept=True)


@pytest.mark.parametrize("seed", range(4))
def test_generated_files_parse_identically(seed):
    rng = random.Random(seed)
    for i in range(50):  # 200 files over the 4 seeds
        text = rule_file(rng.randint(1, 4), n_consts=rng.randint(1, 8), seed=1000 * seed + i)
        _same(text, fast_must_accept=True)
        _same(_respaced(text, rng), fast_must_accept=True)


@pytest.mark.parametrize("seed", range(4))
def test_broken_files_fall_back_or_agree(seed):
    """Deleted, doubled and swapped tokens: the fast path never accepts what lark rejects."""
    rng = random.Random(100 + seed)
    for i in range(50):
        toks = [t.value for t in _lark_tokens(rule_file(1, n_consts=3, seed=i))]
        for _ in range(rng.randint(1, 3)):
            j = rng.randrange(len(toks))
            op = rng.choice(["drop", "double", "swap"])
            if op == "drop":
                del toks[j]
            elif op == "double":
                toks.insert(j, toks[j])
            elif j + 1 < len(toks):
                toks[j], toks[j + 1] = toks[j + 1], toks[j]
        _same(" ".join(toks), fast_must_accept=False)


def test_tokens_match_the_contextual_lexer():
    rng = random.Random(7)
    for i in range(20):
        text = _respaced(rule_file(2, n_consts=4, seed=i), rng)
        tk = tokenize(text)
        assert tk is not None
        lark_tokens = _lark_tokens(text)
        assert tk.terms == [t.type for t in lark_tokens]
        assert tk.values == [t.value for t in lark_tokens]
        assert tk.lines == [t.line for t in lark_tokens]
        assert tk.cols == [t.column for t in lark_tokens]
        assert tk.end_cols == [t.end_column for t in lark_tokens]


@pytest.mark.parametrize(
    "text",
    [
        "const x = 1 @",  # a character no terminal reads
        "const x = 5 ft",  # a name where no name fits
        "const x = 1\nconst y = (2",  # end of file inside parentheses
        'const s = "open',  # unterminated string
        "class C { hands = 2 m }",  # a unit the class attribute's state does not accept
    ],
)
def test_fast_path_gives_up_on_errors(text):
    assert _parse_fast(text, "t.aff") is None
    assert _reference(text) is None or text.startswith("class")


_AFF = (
    "class Affordance\nclass M is Affordance\naffordance A is M {{\n  plane: {cond}\n  {val}\n}}\n"
)


@pytest.mark.parametrize(
    ("cond", "val"),
    [
        ("area >= 2 m^2", "validate 1b: push, resistance <= 5 N"),
        ("area >= 2 # c\n m^2", "validate # strategy next\n 1b: push, resistance <= 5 N"),
        ("area >= 2m^2 and height < 3cm", "validate\t2a: pull, resistance >= 5 N  # validate 1a"),
        ("label_ok", 'validate 1b: push, resistance <= 5 N # "validate 2b"'),
        ("area >= 2 m^2 and not m > 1 m", "validate 3: push, displacement >= 1 cm"),
    ],
)
def test_units_strategies_and_comments_lex_as_lark_does(cond, val):
    """``UNIT`` only after a number, ``STRATEGY`` only after ``validate``, whatever lies between."""
    text = _AFF.format(cond=cond, val=val)
    tk = tokenize(text)
    lark_tokens = _lark_tokens(text)
    assert tk is not None
    assert list(zip(tk.terms, tk.values, tk.lines, tk.cols, tk.end_cols, strict=True)) == [
        (t.type, t.value, t.line, t.column, t.end_column) for t in lark_tokens
    ]
    _same(text, fast_must_accept=True)


@pytest.mark.parametrize(
    "cond",
    ["area >= m^2", 'area >= 1 m and "x', "area >= 1 m ^ 2", "area >= 1 m^2x", "area >= 1 cm²"],
)
def test_squared_units_and_stray_characters_fall_back(cond):
    text = _AFF.format(cond=cond, val="validate 1b: push, resistance <= 5 N")
    assert tokenize(text) is None
    assert _reference(text) is None


def test_non_ascii_text_positions():
    text = 'class C { label = "żółw" }\nconst é_x = 1\nconst y = 2 cm # ünï\n'
    # `é_x` is not a name: both parsers reject; columns after non-ASCII text stay in characters
    assert _parse_fast(text, "t.aff") is None and _reference(text) is None
    text = 'class C { label = "żółw" }\nconst y = 2 cm # ünï\nconst z = y'
    _same(text, fast_must_accept=True)
    (_, const, _) = _parse_fast(text, "t.aff")
    assert (const.expr.span.col, const.expr.span.end_col) == (11, 15)


def test_makers_build_what_the_classes_build():
    fields = {
        A.Name: ("x",),
        A.Number: (1.0, "1", "m"),
        A.BinOp: ("+", A.Name("a"), A.Name("b")),
        A.Validate: ("1a", None, ("push",), None, "resistance", ">=", A.Name("t")),
    }
    span = A.Span("f", 1, 2, 3, 4)
    for cls, values in fields.items():
        n_spans = len(dataclasses.fields(cls)) - len(values)
        made = A.maker(cls)(*values, *([span] * n_spans))
        assert _dump(made) == _dump(cls(*values, *([span] * n_spans)))
        with pytest.raises(dataclasses.FrozenInstanceError):
            made.span = span  # type: ignore[misc]
