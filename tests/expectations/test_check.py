"""Checks: pass, each failure kind, xfail / xpass, ontology classes, may, match, count."""

from __future__ import annotations

from afford.expectations import parse_expect_text
from afford.expectations._check import check_file
from expect_helpers import expect_text, facts, plane


def run(items: str, f=None):
    ef = parse_expect_text(expect_text(items), "e.yaml")
    f = f or facts()
    return check_file(ef, lambda: f)


def one(items: str, f=None):
    (r,) = run(items, f)
    return r


def test_pass_must_and_must_not():
    r = one("""  - name: the table top supports
    select: {shape: plane, normal: up, height: [0.7, 0.8]}
    must: [Support]
    must_not: [Push, Lift]
""")
    assert r.outcome == "passed" and r.kind is None and r.primitives == (2,)
    assert dict(r.tallies) == {"Support": "tp", "Push": "tn", "Lift": "tn"}


def test_no_match_is_its_own_failure_with_near_misses():
    r = one("""  - name: a table at 1 m
    select: {shape: plane, normal: up, height: [0.95, 1.05]}
    must: [Support]
""")
    assert r.outcome == "failed" and r.kind == "no-match"
    assert "matched no primitive" in r.message
    assert any("plane #2" in d and "height 0.75 m" in d for d in r.details)
    assert r.tallies == ()  # no primitive: no precision/recall entry


def test_missing_explains_the_failing_condition_with_value_threshold_margin():
    small = plane(0, normal=(0, 0, 1), area=0.02, extent=(0.2, 0.1), height=0.4)
    r = one(
        """  - name: the stool supports
    select: {shape: plane, normal: up}
    must: [Support]
""",
        facts([small], {0: (0, 0, 0.4)}),
    )
    assert r.outcome == "failed" and r.kind == "missing"
    assert "plane #0" in r.details[0]
    text = "\n".join(r.details)
    assert "`area >= lambda_1`" in text and "measured 0.02 m^2" in text
    assert "threshold 0.0375 m^2" in text and "margin -0.0175 m^2" in text
    (cond,) = r.conditions
    assert cond["passed"] is False and cond["margin"] < 0 and cond["affordance"] == "Support"
    assert dict(r.tallies) == {"Support": "fn"}


def test_forbidden_names_the_rule_that_fired():
    r = one("""  - name: the box front is not pushed
    select: {shape: plane, normal: horizontal, area: [0.1, 0.3]}
    must_not: [Push]
""")
    assert r.outcome == "failed" and r.kind == "forbidden"
    assert "Push fired on 1 selected" in r.message
    assert "whole_body.aff:" in r.details[0] and "closest to failing" in r.details[1]
    assert dict(r.tallies) == {"Push": "fp"}


def test_an_ontology_class_means_any_subclass():
    r = one("""  - name: the rail stabilises
    select: {shape: cylinder, axis: horizontal}
    must: [Stabilization]
    must_not: [Support]
""")
    assert r.outcome == "passed"  # Hold is a Stabilization
    r = one("""  - name: the rail is not manipulated
    select: {shape: cylinder, axis: horizontal}
    must_not: [Manipulation]
""")
    assert r.kind == "forbidden" and "Grasp" in r.message


def test_may_excepts_classes_from_must_not():
    r = one("""  - name: nothing but grasping the mug
    select: {shape: cylinder, radius: [3 cm, 6 cm]}
    must_not: [Manipulation]
    may: [Grasp, Lift]
""")
    assert r.outcome == "passed"
    r = one("""  - name: nothing but grasping the mug
    select: {shape: cylinder, radius: [3 cm, 6 cm]}
    must_not: [Manipulation]
    may: [Grasp]
""")
    assert r.kind == "forbidden" and "Lift" in r.message


def test_match_any_or_all():
    items = """  - name: horizontal planes support
    select: {shape: plane, normal: up}
    must: [Lean]
    match: {m}
"""
    assert one(items.replace("{m}", "any")).kind == "missing"
    items = """  - name: vertical planes
    select: {shape: plane, normal: horizontal}
    must: [Push]
    match: {m}
"""
    assert one(items.replace("{m}", "any")).outcome == "passed"  # the box front
    r = one(items.replace("{m}", "all"))
    assert r.kind == "missing" and "every of 2" in r.message and "plane #1" in r.details[0]


def test_min_confidence():
    items = """  - name: the mug
    select: {shape: cylinder, radius: [3 cm, 6 cm]}
    must: [Grasp]
    min_confidence: {c}
"""
    assert one(items.replace("{c}", "0.5")).outcome == "passed"  # prior 0.5
    r = one(items.replace("{c}", "0.6"))
    assert r.kind == "low-confidence" and "0.50 < min_confidence 0.6" in "\n".join(r.details)


def test_count():
    base = "  - name: c\n    count: {select: {shape: cylinder}, with: Grasp, %s}\n"
    assert one(base % "at_least: 2").outcome == "passed"
    r = one(base % "at_least: 3")
    assert r.kind == "count" and "2 of 2 selected with Grasp, wanted at least 3" in r.message
    assert one(base % "at_most: 1").kind == "count"
    assert (
        one("  - name: c\n    count: {select: {shape: sphere}, at_most: 1}\n").outcome == "passed"
    )
    # a count that needs one and finds no primitive fails as no-match; at_most: 0 does not
    nothing = "  - name: c\n    count: {select: {shape: sphere, height: [2, 3]}, %s}\n"
    assert one(nothing % "at_least: 1").kind == "no-match"
    assert one(nothing % "at_most: 0").outcome == "passed"


def test_xfail_and_xpass():
    failing = """  - name: the ball is graspable
    select: {shape: sphere}
    must: [Grasp]
    xfail: the hand closes around 11 cm at most
"""
    r = one(failing)
    assert r.outcome == "xfailed" and not r.bad and r.kind == "missing"
    r = one(failing.replace("must: [Grasp]", "must: [Push]"))
    assert r.outcome == "xpassed" and r.bad and "remove the xfail" in r.message


def test_every_expectation_is_checked_in_order():
    results = run("""  - {name: a, select: {shape: sphere}, must: [Push]}
  - {name: b, select: {shape: sphere}, must: [Grasp]}
  - {name: c, select: {shape: plane, height: [5, 6]}, must: [Support]}
""")
    assert [(r.name, r.outcome, r.kind) for r in results] == [
        ("a", "passed", None),
        ("b", "failed", "missing"),
        ("c", "failed", "no-match"),
    ]
    assert [r.line for r in results] == [4, 5, 6]
