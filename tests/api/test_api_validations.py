"""Validations over HTTP: forces or evidence → afford.validation/1; idempotent retries."""

from __future__ import annotations

import numpy as np
import pytest
from api_helpers import AUTH


def push_columns(direction, force_n: float, *, n: int = 2000) -> dict:
    """A push that reaches ``force_n`` along ``direction`` after 0.5 s (1 kHz, 1 N noise; a
    flat reading would look like a clipped sensor)."""
    t = np.arange(n) / 1000.0
    f = np.where(t > 0.5, force_n, 0.0) + np.random.default_rng(0).normal(0.0, 1.0, n)
    d = np.asarray(direction, dtype=float)
    return {"t": t.tolist(), "fx": (f * d[0]).tolist(), "fy": (f * d[1]).tolist(),
            "fz": (f * d[2]).tolist()}  # fmt: skip


@pytest.fixture
def support(client, seeded: int) -> dict:
    items = client.get(
        f"/v1/scenes/{seeded}/hypotheses", headers=AUTH, params={"affordance": "Support"}
    ).json()["items"]
    return items[0]


def post(client, hid: int, body: dict, key: str | None = None):
    headers = dict(AUTH, **({"Idempotency-Key": key} if key else {}))
    return client.post(f"/v1/hypotheses/{hid}/validations", headers=headers, json=body)


def test_forces_decide_and_update(client, support: dict) -> None:
    plan = support["validation"]
    r = post(client, support["id"], {"forces": push_columns(plan["direction"], 150.0)})
    assert r.status_code == 201, r.text
    body = r.json()
    assert body["schema"] == "afford.validation/1"
    assert body["hypothesis"] == support["key"]
    assert body["strategy"] == plan["strategy"] == "1a"
    assert body["decision"] == "validated"
    assert body["resistance_N"] == pytest.approx(150.0, rel=0.05)
    assert body["threshold_N"] == plan["threshold"]
    assert body["confidence_before"] == support["confidence"]
    assert body["confidence_after"] > body["confidence_before"]
    detail = client.get(f"/v1/hypotheses/{support['id']}", headers=AUTH).json()
    assert detail["confidence"] == body["confidence_after"]
    assert detail["version"] == support["version"] + 1
    assert [e["decision"] for e in detail["evidence"]] == ["validated"]
    assert detail["evidence"][0]["result"]["evidence_id"] == detail["evidence"][0]["id"]


def test_weak_push_refutes_and_evidence_accumulates(client, support: dict) -> None:
    plan = support["validation"]
    weak = post(client, support["id"], {"forces": push_columns(plan["direction"], 30.0)})
    assert weak.json()["decision"] == "refuted"
    assert weak.json()["confidence_after"] < support["confidence"]
    confidences = [weak.json()["confidence_after"]]
    for _ in range(3):
        r = post(client, support["id"], {"evidence": {"strategy": "1a", "decision": "refuted",
                                                      "reason": "slid"}})  # fmt: skip
        confidences.append(r.json()["confidence_after"])
    assert confidences == sorted(confidences, reverse=True)
    assert r.json()["status_after"] == "refuted"
    refuted = client.get(
        f"/v1/scenes/{support['scene']}/hypotheses", headers=AUTH, params={"state": "refuted"}
    ).json()["items"]
    assert [h["id"] for h in refuted] == [support["id"]]
    detail = client.get(f"/v1/hypotheses/{support['id']}", headers=AUTH).json()
    assert detail["n_evidence"] == 4
    assert [e["id"] for e in detail["evidence"]] == sorted(e["id"] for e in detail["evidence"])


def test_idempotency_key_counts_once(client, support: dict) -> None:
    body = {"evidence": {"strategy": "1a", "decision": "validated", "reason": "held"}}
    first = post(client, support["id"], body, key="trial-1")
    again = post(client, support["id"], body, key="trial-1")
    assert again.status_code == first.status_code == 201
    assert again.json() == first.json()
    assert again.headers["idempotent-replayed"] == "true"
    assert "idempotent-replayed" not in first.headers
    detail = client.get(f"/v1/hypotheses/{support['id']}", headers=AUTH).json()
    assert detail["n_evidence"] == 1
    other = post(client, support["id"], body, key="trial-2")
    assert other.json()["confidence_after"] > first.json()["confidence_after"]
    reused = post(client, support["id"], {**body, "weight": 0.5}, key="trial-1")
    assert reused.status_code == 422
    assert "Idempotency-Key" in reused.json()["title"]


@pytest.mark.parametrize(
    ("body", "words"),
    [
        ({}, "exactly one of"),
        ({"forces": {"t": [0, 1]}, "evidence": {}}, "exactly one of"),
        ({"forces": {"t": [0, 1]}}, "missing field 'fx'"),
        ({"forces": {"t": [0, 0.1], "fx": [1, 2], "fy": [0, 0], "fz": [0, 0]}}, "body.forces"),
        ({"evidence": {"strategy": "9z", "decision": "validated", "reason": "x"}}, "strategy"),
        ({"evidence": {"strategy": "1a", "decision": "maybe", "reason": "x"}}, "decision"),
        ({"evidence": {"strategy": "1a"}}, "decision"),
        ({"forces": {"t": [0]}, "weight": 2}, "weight"),
        ({"forces": {"t": [0]}, "frame": "hand"}, "frame"),
    ],
)
def test_bad_bodies(client, support: dict, body: dict, words: str) -> None:
    r = post(client, support["id"], body)
    assert r.status_code == 422
    assert r.headers["content-type"] == "application/problem+json"
    assert words in r.text
    detail = client.get(f"/v1/hypotheses/{support['id']}", headers=AUTH).json()
    assert detail["n_evidence"] == 0


def test_unknown_hypothesis(client) -> None:
    body = {"evidence": {"strategy": "1a", "decision": "validated", "reason": "x"}}
    assert post(client, 12345, body).status_code == 404
