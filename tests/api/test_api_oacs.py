"""OACs over HTTP: 409 with the reason before validation, 201 after; outcomes move reliability."""

from __future__ import annotations

import pytest
from api_helpers import AUTH

VALIDATED = {"evidence": {"strategy": "1a", "decision": "validated", "reason": "held 150 N"}}


@pytest.fixture
def support(client, seeded: int) -> dict:
    return client.get(
        f"/v1/scenes/{seeded}/hypotheses", headers=AUTH, params={"affordance": "Support"}
    ).json()["items"][0]


def validate(client, hid: int, n: int) -> dict:
    for _ in range(n):
        r = client.post(f"/v1/hypotheses/{hid}/validations", headers=AUTH, json=VALIDATED)
        assert r.status_code == 201
    return r.json()


def test_refused_before_validation(client, support: dict) -> None:
    r = client.post(f"/v1/hypotheses/{support['id']}/oac", headers=AUTH)
    assert r.status_code == 409
    assert r.headers["content-type"] == "application/problem+json"
    assert "no evidence yet" in r.json()["detail"]
    assert r.json()["hypothesis_state"] == "hypothesis"
    once = validate(client, support["id"], 1)
    assert once["status_after"] == "hypothesis"
    r = client.post(f"/v1/hypotheses/{support['id']}/oac", headers=AUTH)
    assert r.status_code == 409
    assert "not validated" in r.json()["detail"]


def test_refuted_is_refused(client, support: dict) -> None:
    bad = {"evidence": {"strategy": "1a", "decision": "refuted", "reason": "gave way"}}
    for _ in range(3):
        client.post(f"/v1/hypotheses/{support['id']}/validations", headers=AUTH, json=bad)
    r = client.post(f"/v1/hypotheses/{support['id']}/oac", headers=AUTH)
    assert r.status_code == 409
    assert "refuted" in r.json()["detail"]


def test_instantiate_and_outcomes(client, support: dict) -> None:
    assert validate(client, support["id"], 3)["status_after"] == "validated"
    r = client.post(f"/v1/hypotheses/{support['id']}/oac", headers=AUTH)
    assert r.status_code == 201, r.text
    oac = r.json()
    assert r.headers["location"] == f"/v1/oacs/{oac['id']}"
    doc = oac["document"]
    assert doc["schema"] == "afford.oac/1"
    assert doc["hypothesis"] == support["key"]
    assert doc["execution"]["action"] == "support"
    assert oac["reliability"] == doc["reliability"]["mean"]
    again = client.post(f"/v1/hypotheses/{support['id']}/oac", headers=AUTH)
    assert again.status_code == 200 and again.json()["id"] == oac["id"]

    ok = client.post(
        f"/v1/oacs/{oac['id']}/outcomes",
        headers={**AUTH, "Idempotency-Key": "run-1"},
        json={"success": True, "note": "stood on it"},
    )
    assert ok.status_code == 201
    assert ok.json()["reliability"] > oac["reliability"]
    assert ok.json()["n_success"] == 1
    retry = client.post(
        f"/v1/oacs/{oac['id']}/outcomes",
        headers={**AUTH, "Idempotency-Key": "run-1"},
        json={"success": True, "note": "stood on it"},
    )
    assert retry.json() == ok.json()
    fail = client.post(f"/v1/oacs/{oac['id']}/outcomes", headers=AUTH, json={"success": False})
    assert fail.json()["reliability"] < ok.json()["reliability"]
    got = client.get(f"/v1/oacs/{oac['id']}", headers=AUTH).json()
    assert [o["success"] for o in got["outcomes"]] == [True, False]
    assert got["n_success"] == 1 and got["n_failure"] == 1
    assert got["version"] == 3


def test_oac_errors(client, support: dict) -> None:
    assert client.post("/v1/hypotheses/9999/oac", headers=AUTH).status_code == 404
    assert client.get("/v1/oacs/9999", headers=AUTH).status_code == 404
    r = client.post("/v1/oacs/9999/outcomes", headers=AUTH, json={"success": True})
    assert r.status_code == 404
    r = client.post("/v1/oacs/1/outcomes", headers=AUTH, json={"success": "maybe"})
    assert r.status_code == 422
    r = client.post("/v1/oacs/1/outcomes", json={"success": True})
    assert r.status_code == 401
