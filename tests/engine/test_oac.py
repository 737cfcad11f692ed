"""Object-Action Complexes: instantiated only from validated hypotheses; (E, T, M) JSON."""

from __future__ import annotations

import json

import pytest
from afford.engine.oac import OAC, SCHEMA, OACInputError, OACRefused, instantiate
from afford.validation import Belief, Evidence, select_plan, update_confidence

PUSH = {
    "id": "push-4",
    "affordance": "Push",
    "class": "Manipulation",
    "primitive": 4,
    "rule": "rules/table1.aff:110",
    "validation": {
        "strategy": "1b",
        "action": "push",
        "along": "-normal",
        "direction": [-1.0, 0.0, 0.0],
        "measure": "resistance",
        "op": "<=",
        "threshold": 80.0,
        "unit": "N",
        "prior": 0.5,
        "validated_at": 0.9,
        "refuted_at": 0.1,
        "alternatives": [
            {
                "strategy": "3",
                "action": "push",
                "along": "-normal",
                "direction": [-1, 0, 0],
                "measure": "displacement",
                "op": ">=",
                "threshold": 0.02,
                "unit": "m",
            }
        ],
    },
}
LIFT = {
    "id": "lift-4",
    "affordance": "Lift",
    "class": "Manipulation",
    "primitive": 4,
    "validation": dict(
        PUSH["validation"],
        strategy="2b",
        action="grasp and lift",
        along="up",
        direction=[0, 0, 1],
        threshold=100.0,
        alternatives=[],
    ),
}


def belief(hyp, *decisions, strategy="1b"):
    b = Belief.from_plan(hyp["id"], select_plan(hyp["validation"], measure="resistance"))
    for d in decisions:
        b = update_confidence(b, Evidence(strategy, d, "test"))
    return b


def test_refused_before_validation_with_the_reason():
    with pytest.raises(OACRefused, match="push-4 has no evidence yet") as exc:
        instantiate(PUSH, belief(PUSH))
    assert exc.value.status == "hypothesis"
    with pytest.raises(OACRefused, match=r"not validated: confidence 0\.85 < 0\.9 after 1 trial"):
        instantiate(PUSH, belief(PUSH, "validated"))
    with pytest.raises(OACRefused, match=r"refuted: confidence 0\.0[0-9]+ ≤ 0\.1") as exc:
        instantiate(PUSH, belief(PUSH, "refuted", "refuted"))
    assert exc.value.status == "refuted"
    with pytest.raises(OACRefused, match="inconclusive"):
        instantiate(PUSH, belief(PUSH, "validated", "inconclusive"))


def test_push_oac_from_a_validated_hypothesis():
    b = belief(PUSH, "validated", "validated")
    oac = instantiate(PUSH, b)
    e, t, m = oac.execution, oac.prediction, oac.reliability
    assert (oac.id, e.action, e.end_effectors, e.strategy) == (
        "oac-push-4",
        "push",
        ("hand",),
        "1b",
    )
    assert e.force_direction == e.approach_direction == (-1.0, 0.0, 0.0)
    assert e.force_limit_n == 80.0
    assert e.contact_points is None and e.grasp_points is None and e.base_placement is None
    assert (t.effect, t.min_displacement_m) == ("moves", 0.02)
    assert "≥ 0.02 m along the push" in t.text
    assert m.mean == pytest.approx(b.confidence) and oac.confidence == b.confidence


def test_lift_oac_uses_both_hands_and_predicts_a_rise():
    oac = instantiate(
        LIFT, belief(LIFT, "validated", "validated", strategy="2b"), lift_height_m=0.1
    )
    assert oac.execution.end_effectors == ("left_hand", "right_hand")
    assert oac.execution.approach_direction is None  # from the grasp points (issue 11)
    assert (oac.prediction.effect, oac.prediction.min_displacement_m) == ("rises", 0.1)
    assert oac.prediction.direction == (0.0, 0.0, 1.0)


def test_reliability_follows_outcomes_in_any_order():
    oac = instantiate(PUSH, belief(PUSH, "validated", "validated"))
    a = oac.with_outcome(True).with_outcome(False).with_outcome(True)
    b = oac.with_outcome(False).with_outcome(True).with_outcome(True)
    assert a.reliability == b.reliability
    assert oac.with_outcome(True).reliability.mean > oac.reliability.mean
    assert oac.with_outcome(False).reliability.mean < oac.reliability.mean
    c0 = oac.reliability.prior_confidence
    assert a.reliability.mean == pytest.approx((2 * c0 + 2) / (2 + 3))


def test_json_round_trip_and_the_grasp_plug_in():
    oac = instantiate(PUSH, belief(PUSH, "validated", "validated")).with_outcome(True)
    oac = oac.with_grasp(contact_points=[[0.5, 0.0, 0.8]], base_placement={"x": 0.1, "y": 0.2})
    doc = json.loads(json.dumps(oac.to_json()))
    assert doc["schema"] == SCHEMA == "afford.oac/1"
    assert doc["execution"]["contact_points"] == [[0.5, 0.0, 0.8]]
    assert doc["execution"]["force_limit_N"] == 80.0
    assert OAC.from_json(doc) == oac


def test_bad_documents_name_the_field():
    with pytest.raises(OACInputError, match="field 'schema'"):
        OAC.from_json({"schema": "afford.extract/1"}, source="x.json")
    doc = instantiate(PUSH, belief(PUSH, "validated", "validated")).to_json()
    del doc["prediction"]
    with pytest.raises(OACInputError, match=r"x\.json: missing field 'prediction'"):
        OAC.from_json(doc, source="x.json")
    with pytest.raises(OACInputError, match="belief is for 'push-4', not 'lift-4'"):
        instantiate(LIFT, belief(PUSH, "validated", "validated"))
