"""Checker: every diagnostic code, with its exact message and position."""

from __future__ import annotations

import pytest
from afford.engine import (
    CODES,
    RuleError,
    check_rules,
    check_rules_text,
    load_rules,
    load_rules_text,
)
from engine_helpers import PRELUDE, PRELUDE_LINES

L = PRELUDE_LINES + 1  # first line after the prelude

VAL = "\n validate 1b: push, resistance <= 40 N"

CASES = [
    (
        "unknown-name",
        f"affordance A is Manipulation {{ plane: area >= min_aera{VAL} }}\nconst min_area = 1 m^2",
        f"t.aff:{L}:47: error[unknown-name]: unknown name `min_aera`; did you mean `min_area`?",
    ),
    (
        "unknown-name",
        "const x = robot.hand_spam\n"
        f"affordance A is Manipulation {{ plane: extent_minor <= x{VAL} }}",
        f"t.aff:{L}:11: error[unknown-name]: robot `r` has no field `hand_spam`; did you mean "
        "`hand_span`?",
    ),
    (
        "unknown-name",
        f"affordance A is Manipulatoin {{ plane: area >= 1 m^2{VAL} }}",
        f"t.aff:{L}:17: error[unknown-name]: affordance `A`: unknown class `Manipulatoin`; did you "
        "mean `Manipulation`?",
    ),
    (
        "unknown-name",
        f"affordance A is Manipulation {{ plane: extent_major >= mn(1 m, 2 m){VAL} }}",
        f"t.aff:{L}:55: error[unknown-name]: unknown function `mn` (functions: min, max, abs, "
        "angle); did you mean `min`?",
    ),
    (
        "unknown-name",
        "affordance A is Manipulation { plane: area >= 1 m^2\n"
        " validate 4: push, resistance <= 40 N }",
        f"t.aff:{L + 1}:11: error[unknown-name]: unknown validation strategy `4` (strategies: 1a, "
        "1b, 2a, 2b, 3)",
    ),
    (
        "unknown-name",
        f"affordance A is Manipulation {{ plane: area >= 1 m^2{VAL}\n"
        " confidence prior = 0.5, prio = 0.4 }",
        f"t.aff:{L + 2}:26: error[unknown-name]: unknown confidence key `prio` (keys: prior, "
        "validated, refuted); did you mean `prior`?",
    ),
    (
        "wrong-shape",
        f"affordance A is Manipulation {{ plane: radius <= 5 cm{VAL} }}",
        f"t.aff:{L}:39: error[wrong-shape]: `radius` is not a property of a plane (plane has: "
        "normal, area, extent_major, extent_minor, height, horizontal_extent, vertical_extent, "
        "top_height, bottom_height, camera_distance, robot_distance, rms, n_points, free_standing, "
        "attached)",
    ),
    (
        "wrong-shape",
        "affordance A is Manipulation { sphere: radius <= 5 cm\n"
        " validate 1b: push along -normal, resistance <= 40 N }",
        f"t.aff:{L + 1}:27: error[wrong-shape]: `normal` is not a property of a sphere "
        "(sphere has: "
        "radius, diameter, height, horizontal_extent, vertical_extent, top_height, bottom_height, "
        "camera_distance, robot_distance, rms, n_points, free_standing, attached)",
    ),
    (
        "unit-mismatch",
        f"const lean_min_height = 1 m\naffordance A is Manipulation {{ plane: area >= "
        f"lean_min_height{VAL} }}",
        f"t.aff:{L + 1}:47: error[unit-mismatch]: `area` is m^2 but `lean_min_height` is m",
    ),
    (
        "unit-mismatch",
        f"const x = 15 deg + 3 N\naffordance A is Manipulation {{ plane: x > 0 deg{VAL} }}",
        f"t.aff:{L}:11: error[unit-mismatch]: cannot add N to deg: `15 deg` is deg but `3 N` is N",
    ),
    (
        "unit-mismatch",
        f"affordance A is Manipulation {{ plane: normal aligned up within 15{VAL} }}",
        f"t.aff:{L}:64: error[unit-mismatch]: the tolerance after `within` must be an angle "
        "(deg or "
        "rad); `15` is a plain number",
    ),
    (
        "unit-mismatch",
        "affordance S is Stabilization { plane: area >= 1 m^2\n"
        " validate 1a: push, resistance >= 40 kg }",
        f"t.aff:{L + 1}:35: error[unit-mismatch]: resistance is N but `40 kg` is kg",
    ),
    (
        "type-mismatch",
        f"affordance A is Manipulation {{ plane: area and free_standing{VAL} }}",
        f"t.aff:{L}:39: error[type-mismatch]: `and` needs conditions on both sides; `area` is m^2",
    ),
    (
        "type-mismatch",
        f"affordance A is Manipulation {{ plane: area{VAL} }}",
        f"t.aff:{L}:39: error[type-mismatch]: a clause needs a condition; `area` is m^2",
    ),
    (
        "type-mismatch",
        f"affordance A is Manipulation {{ plane: extent_major >= robot.urdf{VAL} }}",
        f"t.aff:{L}:55: error[type-mismatch]: robot field `urdf` is text, not a quantity",
    ),
    (
        "empty-range",
        f"affordance A is Manipulation {{ cylinder: radius in [5 cm, 1 cm]{VAL} }}",
        f"t.aff:{L}:42: error[empty-range]: empty range: `5 cm` is more than `1 cm`",
    ),
    (
        "duplicate-definition",
        "const a = 1 m\nconst a = 2 m\n"
        f"affordance A is Manipulation {{ plane: extent_major >= a{VAL} }}",
        f"t.aff:{L + 1}:7: error[duplicate-definition]: constant `a` is already defined at "
        f"t.aff:{L}; use `override a = ...` in the including file to change it",
    ),
    (
        "duplicate-definition",
        f"affordance A is Manipulation {{ plane: area >= 1 m^2\n plane: area <= 2 m^2{VAL} }}",
        f"t.aff:{L + 1}:2: error[duplicate-definition]: affordance `A` has two plane clauses; join "
        "them with `or`",
    ),
    (
        "duplicate-definition",
        f"affordance A is Manipulation {{ plane: true{VAL} }}\n"
        f"affordance A is Manipulation {{ plane: true{VAL} }}",
        f"t.aff:{L + 2}:12: error[duplicate-definition]: affordance `A` is already defined at "
        f"t.aff:{L}",
    ),
    (
        "not-constant",
        f"const a = area\naffordance A is Manipulation {{ plane: area >= a{VAL} }}",
        f"t.aff:{L}:11: error[not-constant]: constant `a` cannot use `area`: it is a property of "
        "each primitive",
    ),
    (
        "cyclic-definition",
        "const a = b\nconst b = a\n"
        f"affordance A is Manipulation {{ plane: extent_major >= a{VAL} }}",
        f"t.aff:{L + 1}:11: error[cyclic-definition]: constant `a` is defined in terms of itself",
    ),
    (
        "cyclic-definition",
        "class X is Y\nclass Y is X",
        f"t.aff:{L}:7: error[cyclic-definition]: class `X` is its own ancestor: X -> Y -> X",
    ),
    (
        "bad-override",
        "override a = 1 m",
        f"t.aff:{L}:10: error[bad-override]: `override a`: no included file defines constant `a`",
    ),
    (
        "strategy-mismatch",
        "affordance Support is Stabilization { plane: area >= 1 m^2\n"
        " validate 1b: push along -normal, resistance <= 40 N }",
        f"t.aff:{L + 1}:11: error[strategy-mismatch]: `Support` is a Stabilization affordance, "
        "validated by 1a or 2a (it must resist); 1b tests that it gives way",
    ),
    (
        "strategy-mismatch",
        "affordance Push is Manipulation { plane: area >= 1 m^2\n"
        " validate 2a: grasp and pull, resistance >= 40 N }",
        f"t.aff:{L + 1}:11: error[strategy-mismatch]: `Push` is a Manipulation affordance, "
        "validated by 1b or 2b or 3 (it must give way); 2a tests that it resists",
    ),
    (
        "strategy-mismatch",
        "affordance S is Stabilization { plane: area >= 1 m^2\n"
        " validate 1a: push along -normal, resistance <= 40 N }",
        f"t.aff:{L + 1}:2: error[strategy-mismatch]: strategy 1a: the object must resist "
        "(resistance >= ϑ); use `>=`, not `<=`",
    ),
    (
        "strategy-mismatch",
        "affordance S is Stabilization { plane: area >= 1 m^2\n"
        " validate 2a: push, resistance >= 40 N }",
        f"t.aff:{L + 1}:15: error[strategy-mismatch]: strategy 2a is `grasp and lift` or `grasp "
        "and pull`, not `push`",
    ),
    (
        "strategy-mismatch",
        "affordance M is Manipulation { plane: area >= 1 m^2\n"
        " validate 3: push, resistance >= 4 N }",
        f"t.aff:{L + 1}:20: error[strategy-mismatch]: strategy 3 measures displacement, not "
        "resistance",
    ),
    (
        "bad-confidence",
        "confidence prior = 0.95, validated = 0.9",
        f"t.aff:{L}:1: error[bad-confidence]: confidence policy needs refuted < prior < validated; "
        "got refuted = 0.1, prior = 0.95, validated = 0.9",
    ),
    (
        "bad-confidence",
        "confidence prior = 1.5",
        f"t.aff:{L}:12: error[bad-confidence]: `prior = 1.5` is outside [0, 1]",
    ),
    (
        "parent-mismatch",
        f"class Push is Stabilization\naffordance Push is Manipulation {{ plane: true{VAL} }}",
        f"t.aff:{L + 1}:20: error[parent-mismatch]: affordance `Push` is declared `is "
        f"Manipulation` but class `Push` has parent `Stabilization` at t.aff:{L}",
    ),
    (
        "invalid-value",
        f"const a = 1 m / 0\naffordance A is Manipulation {{ plane: extent_major >= a{VAL} }}",
        f"t.aff:{L}:11: error[invalid-value]: division by zero in constant `a`",
    ),
]


@pytest.mark.parametrize(
    ("code", "text", "header"), CASES, ids=[f"{c}-{i}" for i, (c, _, _) in enumerate(CASES)]
)
def test_error(code, text, header):
    diags = check_rules_text(PRELUDE + text, "t.aff")
    errors = [d for d in diags if d.severity == "error"]
    assert errors, diags
    assert errors[0].code == code
    assert errors[0].header == header
    with pytest.raises(RuleError) as exc:
        load_rules_text(PRELUDE + text, "t.aff")
    assert exc.value.diagnostics[0].header == header


def test_warnings_unused_const_and_missing_validation():
    diags = check_rules_text(
        PRELUDE + "const a = 1 m\naffordance A is Manipulation { plane: area >= 1 m^2 }", "t.aff"
    )
    assert [d.header for d in diags] == [
        f"t.aff:{L}:7: warning[unused-const]: constant `a` is never used",
        f"t.aff:{L + 1}:32: warning[missing-validation]: the plane clause of `A` has no "
        "`validate` line",
    ]
    rs = load_rules_text(PRELUDE + "const a = 1 m", "t.aff")  # warnings do not stop loading
    assert rs.diagnostics[0].code == "unused-const"


def test_every_code_has_a_test_and_a_docs_section():
    from engine_helpers import REPO

    tested = {c for c, _, _ in CASES} | {
        "unused-const",
        "missing-validation",
        "syntax-error",
        "include-not-found",
        "include-cycle",
    }
    assert tested == set(CODES)
    docs = (REPO / "docs" / "rules.md").read_text()
    for code in CODES:
        assert f"### `{code}`" in docs, code


def test_include_override_and_robot_replacement(tmp_path):
    (tmp_path / "base.aff").write_text(
        PRELUDE + "const min_r = 1 cm\nconst max_r = robot.hand_span / 2\n"
        "affordance G is Manipulation { cylinder: radius in [min_r, max_r]\n"
        "  validate 2b: grasp and pull, resistance <= 10 N }\n"
    )
    (tmp_path / "bot.aff").write_text(
        'include "base.aff"\nrobot small { hand_span = 6 cm  max_push = 1 N }\n'
        "override min_r = 2 cm\n"
    )
    rs = load_rules(tmp_path / "bot.aff")
    assert rs.robot.name == "small"
    assert rs.constants["min_r"][0] == pytest.approx(0.02)
    assert rs.constants["max_r"][0] == pytest.approx(0.03)  # robot of the including file
    assert [f.rsplit("/", 1)[-1] for f in rs.files] == ["base.aff", "bot.aff"]


def test_override_unit_must_match(tmp_path):
    (tmp_path / "base.aff").write_text("const a = 1 cm\nconst b = 2 * a\n")
    (tmp_path / "bot.aff").write_text('include "base.aff"\noverride a = 1 m^2\n')
    (d,) = [d for d in check_rules(tmp_path / "bot.aff") if d.severity == "error"]
    assert d.code == "unit-mismatch" and d.line == 2 and d.col == 14
    assert d.message.startswith("override of `a` is m^2 but the constant is m")


def test_override_in_the_defining_file_is_refused(tmp_path):
    (tmp_path / "a.aff").write_text("const a = 1 cm\noverride a = 2 cm\nconst b = a\n")
    errs = [d for d in check_rules(tmp_path / "a.aff") if d.severity == "error"]
    assert errs[0].code == "bad-override" and (errs[0].line, errs[0].col) == (2, 10)


def test_include_not_found_and_cycle(tmp_path):
    (tmp_path / "a.aff").write_text('include "missing.aff"\n')
    (d,) = check_rules(tmp_path / "a.aff")
    assert d.code == "include-not-found" and (d.line, d.col) == (1, 1)
    assert d.message.startswith("cannot read `") and "missing.aff" in d.message
    (tmp_path / "x.aff").write_text('include "y.aff"\n')
    (tmp_path / "y.aff").write_text('\ninclude "x.aff"\n')
    (d,) = check_rules(tmp_path / "x.aff")
    assert d.code == "include-cycle" and d.line == 2 and d.file.endswith("y.aff")
    assert "include cycle:" in d.message


def test_missing_root_file(tmp_path):
    (d,) = check_rules(tmp_path / "nope.aff")
    assert d.code == "include-not-found"


def test_non_utf8_file(tmp_path):
    (tmp_path / "b.aff").write_bytes(b"const a = \xff\n")
    (d,) = check_rules(tmp_path / "b.aff")
    assert d.code == "syntax-error" and "UTF-8" in d.message


def test_all_errors_reported_in_one_pass():
    text = PRELUDE + (
        "affordance A is Manipulation { plane: radius <= 1 m and area >= 1 m\n"
        " validate 1a: push, resistance >= 1 N }"
    )
    codes = [d.code for d in check_rules_text(text, "t.aff") if d.severity == "error"]
    assert codes == ["wrong-shape", "unit-mismatch", "strategy-mismatch"]


def test_shipped_rule_files_check_clean():
    from engine_helpers import RULES

    for path in [
        RULES / "table1.aff",
        RULES / "whole_body.aff",
        RULES / "ontology.aff",
        *sorted(RULES.glob("robots/*.aff")),
    ]:
        assert check_rules(path) == [], path
