"""Evaluation, explanations, hypotheses JSON, reload."""

from __future__ import annotations

import subprocess
import sys

import numpy as np
import pytest
from afford.engine import (
    EngineInputError,
    RuleError,
    RuleSetHolder,
    evaluate,
    evaluate_masks,
    explain,
    load_rules,
    load_rules_text,
)
from engine_helpers import PRELUDE, RULES, cylinder, plane, sphere
from hypothesis import given, settings
from hypothesis import strategies as st

TALOS = load_rules(RULES / "robots" / "talos.aff")

SCENE = [
    plane(0, normal=(0, 0, 1), area=20.0, extent=(5, 4), height=0.0),  # floor
    plane(1, normal=(1, 0, 0), area=10.0, extent=(4, 2.5), height=1.25),  # wall
    plane(2, normal=(1, 0, 0), area=0.16, extent=(0.4, 0.4), height=0.2),  # box front
    cylinder(3, axis=(1, 0, 0), radius=0.02, length=1.5, height=1.0),  # rail
    cylinder(4, axis=(0, 0, 1), radius=0.035, length=0.1, height=0.8),  # mug
    sphere(5, radius=0.11, height=0.11),  # ball
]


def names(hs, pid):
    return sorted(h.affordance for h in hs if h.primitive == pid)


def test_table1_on_a_hand_made_scene():
    hs = evaluate(TALOS, SCENE)
    assert names(hs, 0) == ["Support"]
    assert names(hs, 1) == ["Lean"]
    assert names(hs, 2) == ["Lift", "Push"]
    assert names(hs, 3) == ["Grasp", "Hold"]
    assert names(hs, 4) == ["Grasp", "Lift"]
    assert names(hs, 5) == ["Lift", "Push"]


def test_hypothesis_json_contract():
    h = next(h for h in evaluate(TALOS, SCENE) if h.affordance == "Support")
    js = h.to_json()
    assert list(js) == [
        "id",
        "affordance",
        "class",
        "primitive",
        "confidence",
        "rule",
        "validation",
        "explanation",
    ]
    assert js["id"] == "support-0" and js["class"] == "Stabilization" and js["primitive"] == 0
    # Support is Table I's own (talos.aff -> whole_body.aff -> table1.aff): its plane clause
    support_line = next(
        k
        for k, line in enumerate((RULES / "table1.aff").read_text().splitlines(), 1)
        if line.strip().startswith("plane: normal aligned up")
    )
    assert js["rule"].endswith(f"table1.aff:{support_line}")
    v = js["validation"]
    assert v["strategy"] == "1a" and v["action"] == "push" and v["direction"] == [0.0, 0.0, -1.0]
    assert (v["measure"], v["op"], v["threshold"], v["unit"]) == ("resistance", ">=", 80.0, "N")
    assert (v["prior"], v["validated_at"], v["refuted_at"]) == (0.5, 0.9, 0.1)
    assert js["confidence"] == 0.5
    (c1, c2) = js["explanation"]
    assert c1["condition"] == "normal aligned up within up_tolerance"
    assert (c1["measured"], c1["threshold"], c1["margin"], c1["unit"]) == (0.0, 15.0, 15.0, "deg")
    assert c2["condition"] == "area >= lambda_1" and c2["passed"] is True
    assert c2["margin"] == pytest.approx(20.0 - 1.5 * 0.027)


def test_push_has_alternative_validation_and_resolved_direction():
    h = next(h for h in evaluate(TALOS, SCENE) if h.affordance == "Push" and h.primitive == 2)
    assert h.validation["strategy"] == "1b"
    assert h.validation["direction"] == [-1.0, 0.0, 0.0]
    (alt,) = h.validation["alternatives"]
    assert alt["strategy"] == "3" and alt["threshold"] == pytest.approx(0.03) and alt["unit"] == "m"


def test_explain_reports_failing_condition_and_margin():
    (lean,) = [e for e in explain(TALOS, SCENE, 2) if e.affordance == "Lean"]
    assert not lean.fired
    failing = {c["condition"]: c["margin"] for c in lean.failing}
    assert failing["area >= lambda_2"] == pytest.approx(0.16 - 4 * 0.08 * 0.70)
    assert failing["top_height >= lean_min_top"] == pytest.approx(0.4 - 0.9)
    text = lean.to_text()
    assert "-> fails `top_height >= lean_min_top` by 0.5 m" in text
    (hold,) = [e for e in explain(TALOS, SCENE, 2) if e.affordance == "Hold"]
    assert not hold.fired and hold.note == "no plane clause (clauses: cylinder)"
    fired = {e.affordance for e in explain(TALOS, SCENE, 2) if e.fired}
    assert fired == {"Push", "Lift"}


def test_explain_unknown_primitive():
    with pytest.raises(EngineInputError, match="no primitive with id 99"):
        explain(TALOS, SCENE, 99)


def test_directed_normal_undirected_axis():
    rs = load_rules_text(
        PRELUDE
        + """
affordance Up is Manipulation { plane: normal aligned up within 10 deg
  cylinder: axis aligned up within 10 deg
  validate 1b: push, resistance <= 1 N }""",
        "t.aff",
    )
    hs = evaluate(
        rs,
        [
            plane(0, normal=(0, 0, -1)),
            plane(1, normal=(0, 0, 1)),
            cylinder(2, axis=(0, 0, 1)),
            cylinder(3, axis=(0, 0.01, -1)),
        ],
    )
    assert [h.primitive for h in hs] == [1, 2, 3]


def test_up_parameter_rotates_the_meaning():
    floor_y = plane(0, normal=(0, 1, 0), area=20.0, extent=(5, 4), axes=((1, 0, 0), (0, 0, 1)))
    assert names(evaluate(TALOS, [floor_y], up=(0, 1, 0)), 0) == ["Support"]
    assert "Support" not in names(evaluate(TALOS, [floor_y]), 0)
    with pytest.raises(EngineInputError, match="up"):
        evaluate(TALOS, [floor_y], up=(0, 0, 0))


def test_extra_free_standing_by_id_and_by_sequence():
    box = plane(7, normal=(1, 0, 0), area=0.16, extent=(0.4, 0.4), height=0.2)
    assert names(evaluate(TALOS, [box], extra={"free_standing": {7: False}}), 7) == []
    assert names(evaluate(TALOS, [box], extra={"attached": [True]}), 7) == []
    assert names(evaluate(TALOS, [box], extra={"free_standing": [True]}), 7) == ["Lift", "Push"]
    with pytest.raises(EngineInputError, match="not a scalar property"):
        evaluate(TALOS, [box], extra={"colour": [1]})
    with pytest.raises(EngineInputError, match="2 values for 1 primitives"):
        evaluate(TALOS, [box], extra={"free_standing": [True, False]})


def test_robot_distance_needs_robot_position():
    rs = load_rules_text(
        PRELUDE
        + """
affordance Near is Manipulation { sphere: robot_distance <= 1 m
  validate 1b: push, resistance <= 1 N }""",
        "t.aff",
    )
    ball = sphere(0, center=(2, 0, 0))
    assert evaluate(rs, [ball]) == []
    assert len(evaluate(rs, [ball], robot_position=(1.5, 0, 0))) == 1
    (e,) = explain(rs, [ball], 0)
    assert e.conditions[0]["measured"] is None and e.conditions[0]["passed"] is False


def test_not_and_or_explanations():
    rs = load_rules_text(
        PRELUDE
        + """
affordance N is Manipulation { sphere: not radius > 5 cm or height > 3 m
  validate 1b: push, resistance <= 1 N }""",
        "t.aff",
    )
    (e,) = explain(rs, [sphere(0, radius=0.1, height=0.1)], 0)
    assert not e.fired
    c = {x["condition"]: x for x in e.conditions}
    assert c["not radius > 5 cm"]["passed"] is False
    assert c["not radius > 5 cm"]["margin"] == pytest.approx(-0.05)
    assert c["height > 3 m"]["passed"] is False
    assert evaluate(rs, [sphere(1, radius=0.01)])[0].primitive == 1


rand = np.random.default_rng(0)


def _random_prims(n, rng):
    out = []
    for i in range(n):
        k = rng.integers(3)
        v = rng.normal(size=3)
        v /= np.linalg.norm(v)
        if k == 0:
            a = np.cross(v, [0.3, 0.5, 0.8])
            a /= np.linalg.norm(a)
            b = np.cross(v, a)
            out.append(
                plane(
                    i,
                    normal=tuple(v),
                    area=float(rng.uniform(0, 5)),
                    extent=tuple(sorted(rng.uniform(0, 3, 2), reverse=True)),
                    axes=(tuple(a), tuple(b)),
                    height=float(rng.uniform(0, 2)),
                )
            )
        elif k == 1:
            out.append(
                cylinder(
                    i,
                    axis=tuple(v),
                    radius=float(rng.uniform(0.005, 0.3)),
                    length=float(rng.uniform(0, 2)),
                    height=float(rng.uniform(0, 2)),
                )
            )
        else:
            out.append(
                sphere(i, radius=float(rng.uniform(0.005, 0.5)), height=float(rng.uniform(0, 2)))
            )
    return out


@settings(max_examples=25, deadline=None)
@given(st.integers(0, 2**32 - 1))
def test_vectorised_equals_one_at_a_time(seed):
    prims = _random_prims(40, np.random.default_rng(seed))
    together = {(h.primitive, h.affordance) for h in evaluate(TALOS, prims)}
    alone = {(h.primitive, h.affordance) for p in prims for h in evaluate(TALOS, [p])}
    assert together == alone
    fired = {(p.id, e.affordance) for p in prims for e in explain(TALOS, prims, p.id) if e.fired}
    assert fired == together


def test_evaluate_masks_shapes():
    masks = evaluate_masks(TALOS, SCENE)
    assert masks["Support"]["plane"].tolist() == [True, False, False]
    assert set(masks["Hold"]) == {"cylinder"}


def test_bad_primitive_type():
    with pytest.raises(EngineInputError, match="expected Plane, Cylinder or Sphere"):
        evaluate(TALOS, [object()])


def test_holder_reload_is_atomic(tmp_path):
    good = tmp_path / "r.aff"
    good.write_text(
        PRELUDE + "affordance A is Manipulation { plane: true\n"
        "  validate 1b: push, resistance <= 1 N }\n"
    )
    holder = RuleSetHolder.from_path(good)
    first = holder.ruleset
    bad = tmp_path / "bad.aff"
    bad.write_text(PRELUDE + "affordance A is Manipulation { plane: radius > 1 m }\n")
    with pytest.raises(RuleError) as exc:
        holder.reload(bad)
    assert exc.value.diagnostics[0].code == "wrong-shape"
    assert holder.ruleset is first
    diags = holder.reload(bad, raise_on_error=False)
    assert diags[0].code == "wrong-shape" and holder.ruleset is first
    assert holder.reload(RULES / "robots" / "armar3.aff") == []
    assert holder.ruleset is not first and holder.ruleset.robot.name == "armar3"
    with pytest.raises(RuntimeError):
        RuleSetHolder().ruleset  # noqa: B018


def test_robot_profiles_change_results():
    armar = load_rules(RULES / "robots" / "armar3.aff")
    low_rail = [cylinder(0, axis=(1, 0, 0), radius=0.02, length=1.0, height=0.6)]
    assert names(evaluate(TALOS, low_rail), 0) == ["Grasp", "Hold"]
    assert names(evaluate(armar, low_rail), 0) == ["Grasp"]  # override hold_min_height = 70 cm
    pole = [cylinder(0, axis=(0, 0, 1), radius=0.045, length=1.0, height=1.0)]
    assert "Grasp" not in names(evaluate(TALOS, pole), 0)  # 9 cm pole > 8 cm gripper
    assert "Grasp" in names(evaluate(armar, pole), 0)


def test_import_does_not_pull_open3d():
    code = "import afford.engine, sys; assert 'open3d' not in sys.modules, 'open3d imported'"
    subprocess.run([sys.executable, "-c", code], check=True)
