"""Confidence arithmetic: log-odds Bayes filter with a sensor model per strategy."""

from __future__ import annotations

import itertools
import math

import pytest
from afford.validation import (
    SENSOR_MODELS,
    Belief,
    Evidence,
    SensorModel,
    ValidationInputError,
    update_confidence,
)
from afford.validation.confidence import CLAMP


def ev(decision, strategy="1b", weight=1.0, hyp="push-4"):
    return Evidence(
        strategy=strategy, decision=decision, reason="test", weight=weight, hypothesis=hyp
    )


def run(belief, evidence):
    for e in evidence:
        belief = update_confidence(belief, e)
    return belief


B0 = Belief("push-4", prior=0.5, validated_at=0.9, refuted_at=0.1)


def test_documented_numbers():
    m = SENSOR_MODELS["1b"]
    assert m.p("validated", h=True) == pytest.approx(17 / 23)
    assert m.llr("validated") == pytest.approx(math.log(17 / 3))
    one = run(B0, [ev("validated")])
    assert one.confidence == pytest.approx(17 / 20) and one.status == "hypothesis"
    two = run(B0, [ev("validated")] * 2)
    assert two.confidence == pytest.approx(289 / 298) and two.status == "validated"
    assert run(B0, [ev("validated", strategy="3")]).confidence == pytest.approx(9.5 / 10.5)


def test_order_of_evidence_does_not_matter():
    mixed = [
        ev("validated"),
        ev("validated", "3"),
        ev("refuted"),
        ev("validated", weight=0.3),
        ev("inconclusive"),
        ev("validated", "2b"),
    ]
    results = {run(B0, p).log_odds for p in itertools.permutations(mixed)}
    assert len(results) == 1  # exactly the same bits, fsum
    assert {run(B0, p).status for p in itertools.permutations(mixed)} == {"validated"}


def test_agreeing_evidence_accumulates_and_contradicting_lowers():
    cs = [run(B0, [ev("validated")] * k).confidence for k in range(5)]
    assert cs == sorted(cs) and len(set(cs)) == 5
    high = run(B0, [ev("validated")] * 3)
    lower = update_confidence(high, ev("refuted"))
    assert lower.confidence < high.confidence
    assert run(B0, [ev("refuted")] * 2).status == "refuted"


def test_inconclusive_changes_nothing_but_is_kept():
    b = run(B0, [ev("validated"), ev("inconclusive"), ev("inconclusive")])
    assert b.log_odds == run(B0, [ev("validated")]).log_odds
    assert b.counts() == {"validated": 1, "refuted": 0, "inconclusive": 2}
    assert len(b.history) == 3


def test_weight_scales_the_update():
    full = run(B0, [ev("validated")]).log_odds
    assert run(B0, [ev("validated", weight=0.25)]).log_odds == pytest.approx(0.25 * full)
    with pytest.raises(ValidationInputError, match="weight"):
        ev("validated", weight=0.0)


def test_add_one_smoothing_never_makes_a_hypothesis_permanent():
    certain = SensorModel("perfect", (20, 0, 0), (0, 20, 0))
    assert math.isfinite(certain.llr("validated")) and math.isfinite(certain.llr("refuted"))
    b = update_confidence(B0, ev("refuted"), models={"1b": certain})
    b = update_confidence(b, ev("validated"), models={"1b": certain})
    assert b.confidence == pytest.approx(0.5)


def test_clamp_on_read_not_on_store():
    b = run(B0, [ev("validated")] * 40)
    assert b.confidence == 1 - CLAMP and b.log_odds > 60  # stored unclamped
    back = run(b, [ev("refuted")] * 40)
    assert back.confidence == pytest.approx(0.5)  # a clamped store would not return


def test_prior_is_clipped_and_policy_read_from_the_plan():
    from afford.validation import select_plan
    from validation_synth import plan

    b = Belief.from_plan("h", select_plan(plan("1a", 100.0), measure="resistance"))
    assert (b.prior, b.validated_at, b.refuted_at) == (0.5, 0.9, 0.1)
    assert Belief("h", prior=1.0, validated_at=1.0, refuted_at=0.0).confidence == pytest.approx(
        0.98
    )


def test_evidence_for_another_hypothesis_is_refused():
    with pytest.raises(ValidationInputError, match="cannot update"):
        update_confidence(B0, ev("validated", hyp="lift-4"))


def test_belief_json_round_trip_recomputes_the_derived_fields():
    b = run(B0, [ev("validated"), ev("refuted", "3"), ev("inconclusive")])
    d = b.to_json()
    d["confidence"] = 0.123  # derived: ignored on read
    back = Belief.from_json(d)
    assert back == b and back.confidence == b.confidence
