"""`override affordance` and `drop affordance`: replacing what an included file defines."""

from __future__ import annotations

import numpy as np
from afford.engine import _ast as A
from afford.engine import check_rules, evaluate_masks, format_rules, load_rules, parse_rules
from afford.engine._parser import _parse_fast, _parse_reference
from engine_helpers import PRELUDE, RULES, plane

BASE = PRELUDE + (
    "const small = 1 m^2\n"
    "affordance Push is Manipulation {\n"
    "  plane: area <= small\n"
    "  validate 1b: push, resistance <= 10 N\n"
    "}\n"
    "affordance Lift is Manipulation {\n"
    "  plane: area <= 2 m^2\n"
    "  validate 2b: grasp and lift, resistance <= 10 N\n"
    "}\n"
)
BIG_PUSH = (
    "override affordance Push is Manipulation {\n"
    "  plane: area <= 5 m^2\n"
    "  validate 1b: push, resistance <= 10 N\n"
    "}\n"
)


def _files(tmp_path, **texts):
    for name, text in texts.items():
        (tmp_path / f"{name}.aff").write_text(text)
    return tmp_path


def _errors(path):
    return [d for d in check_rules(path) if d.severity == "error"]


def test_both_parsers_read_override_and_drop_alike():
    text = 'include "base.aff"\n' + BIG_PUSH + "drop affordance Lift  # not for this robot\n"
    fast, ref = _parse_fast(text, "t.aff"), _parse_reference(text, "t.aff").statements
    assert fast == ref
    assert [s.span for s in fast] == [s.span for s in ref]
    override, drop = fast[1], fast[2]
    assert type(override) is A.Affordance and override.replaces and override.name == "Push"
    assert override.name_span[1:3] == (2, 21)
    assert drop == A.DropAffordance("Lift") and drop.name_span[1:3] == (6, 17)
    assert not parse_rules(BASE).statements[-1].replaces  # a plain affordance replaces nothing


def test_drop_is_a_reserved_word():
    assert _errors_text("const drop = 1 m")[0].code == "syntax-error"


def _errors_text(text):
    from afford.engine import check_rules_text

    return [d for d in check_rules_text(text, "t.aff") if d.severity == "error"]


def test_format_keeps_override_and_drop():
    text = 'include "base.aff"\n' + BIG_PUSH + "drop   affordance   Lift\n"
    out = format_rules(text)
    assert "override affordance Push is Manipulation {\n" in out
    assert out.endswith("}\ndrop affordance Lift\n")
    assert parse_rules(out).statements == parse_rules(text).statements
    assert format_rules(out) == out


def test_override_replaces_in_place_and_drop_removes(tmp_path):
    d = _files(tmp_path, base=BASE, top='include "base.aff"\n' + BIG_PUSH)
    rs = load_rules(d / "top.aff")
    assert [a.name for a in rs.affordances] == ["Push", "Lift"]  # the override keeps its place
    assert rs.affordance("Push").rule.endswith("top.aff:2")
    assert rs.affordance("Lift").rule.endswith("base.aff:10")
    floorish = [plane(0, area=3.0)]
    masks = evaluate_masks(rs, floorish)
    assert masks["Push"]["plane"].tolist() == [True]  # 3 m^2 <= 5 m^2, not <= 1 m^2
    (d / "top.aff").write_text('include "base.aff"\ndrop affordance Lift\n')
    rs = load_rules(d / "top.aff")
    assert [a.name for a in rs.affordances] == ["Push"]
    assert list(rs.ontology.affordances_for("plane")) == ["Push"]
    assert rs.diagnostics == ()  # `small`, used only by the replaced rule, is not "unused"


def test_the_file_closest_to_the_root_wins(tmp_path):
    d = _files(
        tmp_path,
        base=BASE,
        mid='include "base.aff"\n' + BIG_PUSH,
        top='include "mid.aff"\n' + BIG_PUSH.replace("5 m^2", "7 m^2") + "drop affordance Push\n",
    )
    errs = _errors(d / "top.aff")
    assert [(e.code, e.line) for e in errs] == [("duplicate-definition", 6)]
    assert "already overridden at " in errs[0].message and "top.aff:2" in errs[0].message
    (d / "top.aff").write_text('include "mid.aff"\n' + BIG_PUSH.replace("5 m^2", "7 m^2"))
    rs = load_rules(d / "top.aff")
    assert rs.affordance("Push").rule.endswith("top.aff:2")
    assert evaluate_masks(rs, [plane(0, area=6.0)])["Push"]["plane"].tolist() == [True]


def test_overriding_what_does_not_exist_is_an_error(tmp_path):
    pull = BIG_PUSH.replace("Push", "Pull", 1)
    d = _files(tmp_path, base=BASE, top='include "base.aff"\ndrop affordance Lfit\n' + pull)
    errs = _errors(d / "top.aff")
    assert [(e.code, e.line, e.col) for e in errs] == [
        ("bad-override", 2, 17),
        ("bad-override", 3, 21),
    ]
    assert errs[0].message == (
        "`drop affordance Lfit`: no included file defines affordance `Lfit`; did you mean `Lift`?"
    )
    assert str(errs[1]).split(": error")[0].endswith("top.aff:3:21")


def test_override_must_come_from_an_including_file(tmp_path):
    d = _files(tmp_path, base=BASE + BIG_PUSH)
    (e,) = _errors(d / "base.aff")
    assert e.code == "bad-override" and "is defined in this file" in e.message
    d = _files(tmp_path, base=BASE, other=PRELUDE.split("robot")[0] + BIG_PUSH)
    (d / "top.aff").write_text('include "base.aff"\ninclude "other.aff"\n')
    errs = _errors(d / "top.aff")
    assert any(
        e.code == "bad-override" and "must be in a file that includes" in e.message for e in errs
    )


def test_a_second_plain_definition_points_to_override(tmp_path):
    d = _files(tmp_path, base=BASE, top='include "base.aff"\n' + BIG_PUSH.replace("override ", ""))
    (e,) = _errors(d / "top.aff")
    assert e.code == "duplicate-definition"
    assert e.message.endswith("; use `override affordance Push ...` to replace it")


def test_a_replaced_affordance_is_still_checked(tmp_path):
    bad_base = BASE.replace("area <= small", "area <= smal")
    d = _files(tmp_path, base=bad_base, top='include "base.aff"\n' + BIG_PUSH)
    (e,) = _errors(d / "top.aff")
    assert e.code == "unknown-name" and e.file.endswith("base.aff")


def test_whole_body_builds_on_the_printed_table():
    rs = load_rules(RULES / "whole_body.aff")
    assert [a.name for a in rs.affordances] == ["Support", "Lean", "Grasp", "Hold", "Push", "Lift"]
    assert rs.affordance("Support").rule.split(":")[0].endswith("table1.aff")  # as printed
    for name in ("Lean", "Grasp", "Hold", "Push", "Lift"):
        assert rs.affordance(name).rule.split(":")[0].endswith("whole_body.aff"), name
    table1 = load_rules(RULES / "table1.aff")
    wall = [plane(0, normal=(1, 0, 0), area=0.2, extent=(0.5, 0.4), height=0.2)]
    extra = {"free_standing": np.array([False])}
    assert evaluate_masks(table1, wall, extra=extra)["Push"]["plane"].tolist() == [True]
    assert evaluate_masks(rs, wall, extra=extra)["Push"]["plane"].tolist() == [False]
