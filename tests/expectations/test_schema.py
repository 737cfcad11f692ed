"""The afford.expect/1 loader: what it accepts, and that every bad file names file:line:field."""

from __future__ import annotations

import math

import pytest
from afford.engine import load_rules
from afford.errors import AffordError
from afford.expectations import ExpectationError, load_expect_file, parse_expect_text
from afford.expectations._check import class_names_ok
from expect_helpers import RULES, expect_text
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

GOOD = expect_text(
    """  - name: the table top supports
    select: {shape: plane, normal: up, within: 10 deg, height: [0.70, 0.80]}
    must: [Support]
    must_not: [Push, Lift]
  - name: the mug can be grasped
    select: {shape: cylinder, contains: [0.05, 0.74, 1.3], radius: [3 cm, 6 cm]}
    must: [Grasp]
    min_confidence: 0.4
  - name: three graspable things on the table
    count: {select: {shape: cylinder, height: [0.7, 1.0]}, with: Grasp, at_least: 3}
"""
)


def fails(text: str, file: str = "x.yaml") -> ExpectationError:
    with pytest.raises(ExpectationError) as info:
        parse_expect_text(text, file)
    assert isinstance(info.value, AffordError)  # the CLI prints it as one line, exit 2
    return info.value


def test_the_issue_example_loads_in_si():
    ef = parse_expect_text(GOOD, "x.yaml")
    top, mug, count = ef.expectations
    assert top.select.normal.kind == "up"
    assert math.isclose(math.degrees(top.select.normal.within_rad), 10.0)
    assert (top.select.height.lo, top.select.height.hi) == (0.70, 0.80)
    assert top.must == ("Support",) and top.must_not == ("Push", "Lift")
    assert mug.select.radius.lo == pytest.approx(0.03) and mug.select.radius.hi == pytest.approx(
        0.06
    )
    assert mug.select.contains == (0.05, 0.74, 1.3) and mug.select.tolerance_m == 0.05
    assert mug.min_confidence == 0.4
    assert count.count.with_ == "Grasp" and count.count.at_least == 3
    assert ef.scene.generated == "obstacle" and ef.scene.seed == 0 and ef.scene.views == 3


def test_scene_paths_are_relative_to_the_file(tmp_path):
    f = tmp_path / "sub" / "e.yaml"
    f.parent.mkdir()
    f.write_text(GOOD.replace("generated:obstacle", "../scenes/mug"))
    assert load_expect_file(f).scene.path == f.parent / "../scenes/mug"


def test_typo_in_a_key_names_line_field_and_suggestion():
    text = GOOD.replace("must_not: [Push, Lift]", "must_nto: [Push, Lift]")
    err = fails(text)
    assert err.line == 7 and err.field == "expect[0].must_nto"
    assert "did you mean `must_not`" in str(err)
    assert str(err).startswith("x.yaml:7: expect[0].must_nto: unknown key")


def test_typo_in_a_selector_key():
    err = fails(GOOD.replace("radius: [3 cm", "raduis: [3 cm"))
    assert err.line == 9 and err.field == "expect[1].select.raduis"
    assert "did you mean `radius`" in str(err)


def test_unknown_top_level_key():
    err = fails(GOOD.replace("expect:\n", "expects: 1\nexpect:\n"))
    assert err.line == 3 and err.field == "expects" and "did you mean `expect`" in str(err)


@pytest.mark.parametrize(
    ("old", "new", "field", "words"),
    [
        (
            "radius: [3 cm, 6 cm]",
            "radius: [3 cm^2, 6 cm]",
            "expect[1].select.radius",
            "is m^2, expected m",
        ),
        (
            "radius: [3 cm, 6 cm]",
            "radius: [3 inch, 6 cm]",
            "expect[1].select.radius",
            "unknown unit `inch`",
        ),
        (
            "radius: [3 cm, 6 cm]",
            "radius: [3 cms, 6 cm]",
            "expect[1].select.radius",
            "did you mean `cm`",
        ),
        ("within: 10 deg", "within: 10", "expect[0].select.within", "an angle needs its unit"),
        ("within: 10 deg", "within: 10 cm", "expect[0].select.within", "is m, expected deg"),
        ("height: [0.70, 0.80]", "height: [0.80, 0.70]", "expect[0].select.height", "empty range"),
        ("height: [0.70, 0.80]", "height: 0.7", "expect[0].select.height", "expected a range"),
        ("normal: up", "normal: upp", "expect[0].select.normal", "did you mean `up`"),
        ("normal: up", "normal: [0, 0, 0]", "expect[0].select.normal", "zero vector"),
        (
            "shape: plane, normal",
            "shape: plain, normal",
            "expect[0].select.shape",
            "did you mean `plane`",
        ),
        (
            "shape: cylinder, contains",
            "shape: cylinder, normal: up, contains",
            "expect[1].select.normal",
            "applies to planes",
        ),
        ("min_confidence: 0.4", "min_confidence: 4", "expect[1].min_confidence", "0..1"),
        ("at_least: 3", "at_least: -1", "expect[2].count.at_least", "whole number"),
        ("at_least: 3", "at_least: three", "expect[2].count.at_least", "whole number"),
    ],
)
def test_bad_values_name_their_field(old, new, field, words):
    assert old in GOOD
    err = fails(GOOD.replace(old, new))
    assert err.field == field and words in str(err), str(err)
    assert err.line is not None


def test_bad_schema_string():
    err = fails(GOOD.replace("afford.expect/1", "afford.expect/2"))
    assert (err.line, err.field) == (1, "schema") and "expected afford.expect/1" in str(err)


def test_yaml_syntax_error_has_a_line():
    err = fails(GOOD.replace("must: [Grasp]", "must: [Grasp"))
    assert err.line is not None and "YAML syntax" in str(err)


def test_duplicate_key_is_an_error_not_the_last_one_wins():
    err = fails(GOOD.replace("    must: [Grasp]\n", "    must: [Grasp]\n    must: [Lift]\n"))
    assert err.field == "must" and err.line == 11 and "duplicate key (first on line 10)" in str(err)


@pytest.mark.parametrize(
    ("scene", "words"),
    [
        ("generated:obstacel", "did you mean `obstacle`"),
        ("generated:obstacle?seeds=1", "unknown option `seeds`"),
        ("generated:obstacle?views=0", "views: expected a whole number"),
        ("''", "expected a path"),
    ],
)
def test_bad_scene(scene, words):
    err = fails(GOOD.replace("generated:obstacle", scene))
    assert err.field == "scene" and words in str(err)


def test_generated_scene_options():
    ef = parse_expect_text(
        GOOD.replace("generated:obstacle", "generated:kitchen?seed=2&views=1"), "x"
    )
    assert (ef.scene.generated, ef.scene.seed, ef.scene.views) == ("kitchen", 2, 1)


def test_extract_options():
    text = GOOD.replace(
        "expect:\n", "extract: {up: auto, seed: 3, voxel: 1 cm, attachment: false}\nexpect:\n"
    )
    opts = parse_expect_text(text, "x").extract
    assert opts.up == "auto" and opts.seed == 3
    assert dict(opts.params) == {"voxel_m": pytest.approx(0.01), "attachment": False}
    err = fails(GOOD.replace("expect:\n", "extract: {up: auto, sed: 3}\nexpect:\n"))
    assert err.field == "extract.sed" and "did you mean `seed`" in str(err)


def test_extract_path_and_clutter():
    """``extract: {path: points}`` pins a file to the points path (the default is ``auto``, as
    ``afford extract``); ``clutter: false`` is ``--no-clutter``; both are cache-key options."""

    def extract(options: str):
        return parse_expect_text(GOOD.replace("expect:\n", f"extract: {options}\nexpect:\n"), "x")

    default = parse_expect_text(GOOD, "x").extract
    assert default.params == ()  # run_extract's defaults: ExtractParams(), path auto
    assert dict(extract("{path: points}").extract.params) == {"path": "points"}
    assert dict(extract("{path: grid, clutter: false}").extract.params) == {
        "path": "grid",
        "grid_clutter": False,
    }
    assert extract("{clutter: true}").extract.params == ()  # the default
    assert extract("{path: points}").extract.key() != default.key()
    for options, words in (
        ("{path: pixels}", "auto, grid or points"),
        ("{clutter: maybe}", "true or false"),
        ("{path: points, clutter: false}", "grid path"),
    ):
        err = fails(GOOD.replace("expect:\n", f"extract: {options}\nexpect:\n"))
        assert err.field.startswith("extract.") and words in str(err), str(err)
        assert err.line is not None


def test_structural_errors():
    assert "exactly one of `select` or `count`" in str(
        fails(expect_text("  - name: a\n    must: [Grasp]\n"))
    )
    assert "needs a `name`" in str(
        fails(expect_text("  - select: {shape: plane}\n    must: [Support]\n"))
    )
    assert "needs `must` or `must_not`" in str(
        fails(expect_text("  - name: a\n    select: {shape: plane}\n"))
    )
    assert "in both must and must_not" in str(
        fails(
            expect_text(
                "  - name: a\n    select: {shape: plane}\n    must: [A]\n    must_not: [A]\n"
            )
        )
    )
    assert "duplicate name" in str(
        fails(expect_text("  - {name: a, select: {shape: plane}, must: [A]}\n" * 2))
    )
    assert "non-empty list" in str(
        fails("schema: afford.expect/1\nscene: generated:obstacle\nexpect: []\n")
    )
    assert "expected a mapping" in str(fails("- 1\n"))


def test_unknown_class_names_its_line():
    ruleset = load_rules(RULES)
    ef = parse_expect_text(GOOD.replace("must: [Grasp]", "must: [Grsp]"), "x.yaml")
    with pytest.raises(ExpectationError) as info:
        class_names_ok(ef, ruleset)
    assert info.value.line == 10 and "did you mean `Grasp`" in str(info.value)


def test_unreadable_file(tmp_path):
    with pytest.raises(ExpectationError, match="cannot read"):
        load_expect_file(tmp_path / "missing.yaml")


# -- fuzz: any text loads or raises afford's error, never anything else ----------------------
_WORDS = st.sampled_from(
    ["schema", "afford.expect/1", "scene", "generated:obstacle", "expect", "name", "select",
     "shape", "plane", "normal", "up", "within", "10 deg", "height", "[0, 1]", "must", "[Support]",
     "count", "at_least", "3", "-", ":", " ", "\n", "  ", "{", "}", "[", "]", ",", "&a", "*a",
     "!!x", "radius", "3 cm", "null", "'", '"', "\t", "contains", "[1, 2, 3]"]
)  # fmt: skip


@settings(
    max_examples=300, derandomize=True, deadline=None, suppress_health_check=[HealthCheck.too_slow]
)
@given(st.lists(_WORDS, max_size=40).map("".join))
def test_fuzz_loader_text(text):
    try:
        parse_expect_text(text, "fuzz.yaml")
    except ExpectationError:
        pass


@settings(max_examples=200, derandomize=True, deadline=None)
@given(st.integers(0, len(GOOD) - 1), st.sampled_from(["", " ", ":", "\n", "-", "[", "x", "#"]))
def test_fuzz_loader_mutations(pos, char):
    text = GOOD[:pos] + char + GOOD[pos + 1 :]
    try:
        parse_expect_text(text, "fuzz.yaml")
    except ExpectationError:
        pass
