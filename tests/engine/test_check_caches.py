"""What the checker computes once and reuses (policies, property reads, validations, dimensions)
gives the diagnostics and the compiled rules it gave when everything was worked out each time."""

from __future__ import annotations

import numpy as np
from afford.engine import check_rules_text, evaluate, load_rules_text
from engine_helpers import PRELUDE, PRELUDE_LINES, cylinder, plane

L = PRELUDE_LINES + 1  # first line after the prelude
VAL = "\n validate 1b: push, resistance <= 40 N"


def _headers(text: str) -> list[str]:
    return [d.header for d in check_rules_text(PRELUDE + text, "t.aff")]


def test_a_faulty_default_policy_is_reported_at_every_affordance():
    text = (
        "confidence prior = 0.95\n"
        f"affordance A is Manipulation {{ plane: area >= 1 m^2{VAL} }}\n"
        f"affordance B is Manipulation {{ plane: area >= 2 m^2{VAL} }}\n"
    )
    bad = [h for h in _headers(text) if "bad-confidence" in h]
    assert [h.split(":")[1] for h in bad] == [str(L + 1), str(L + 3)]


def test_a_sound_default_policy_is_shared_and_an_own_line_still_wins():
    rs = load_rules_text(
        PRELUDE + "confidence prior = 0.4\n"
        f"affordance A is Manipulation {{ plane: area >= 1 m^2{VAL} }}\n"
        f"affordance B is Manipulation {{ plane: area >= 2 m^2{VAL}\n confidence prior = 0.3 }}\n"
        f"affordance C is Manipulation {{ plane: area >= 3 m^2{VAL} }}\n",
        "t.aff",
    )
    priors = [a.confidence.prior for a in rs.affordances]
    assert priors == [0.4, 0.3, 0.4]


def test_a_property_read_is_checked_for_each_shape():
    text = (
        f"affordance A is Manipulation {{ plane: area >= 1 m^2{VAL} }}\n"
        f"affordance B is Manipulation {{ cylinder: area >= 1 m^2{VAL} }}\n"
    )
    assert any(f"t.aff:{L + 2}:" in h and "wrong-shape" in h for h in _headers(text))


def test_a_condition_property_is_a_leaf_wherever_it_is_read():
    rs = load_rules_text(
        PRELUDE + "affordance A is Manipulation {\n"
        " plane: free_standing and area >= 1 m^2\n"
        " cylinder: free_standing and radius <= 1 m" + VAL + "\n}\n",
        "t.aff",
    )
    (aff,) = rs.affordances
    assert [leaf.kind for leaf in aff.clauses["plane"].leaves] == ["bool", "compare"]
    assert [leaf.kind for leaf in aff.clauses["cylinder"].leaves] == ["bool", "compare"]


def test_shared_validations_and_dimensions_evaluate_as_before():
    rs = load_rules_text(
        PRELUDE + "const a_m = 0.5 m\n"
        "affordance A is Manipulation {\n"
        " plane: area >= a_m * a_m and extent_major / a_m >= 1\n"
        " cylinder: radius * 2 <= a_m" + VAL + "\n}\n",
        "t.aff",
    )
    (aff,) = rs.affordances
    va, vb = aff.clauses["plane"].validations, aff.clauses["cylinder"].validations
    assert va == vb and va[0].threshold == 40.0 and va[0].rule == f"t.aff:{L + 4}"
    prims = [
        plane(0, area=0.3, extent=(0.6, 0.5)),
        plane(1, area=0.2),
        cylinder(2, radius=0.2),
        cylinder(3, radius=0.3),
    ]
    got = sorted(h.primitive for h in evaluate(rs, prims))
    assert got == [0, 2]
    assert np.isclose(rs.constants["a_m"][0], 0.5)
