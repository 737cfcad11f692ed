"""Rule sets over HTTP (checked before they replace the active one) and the ontology."""

from __future__ import annotations

from afford.resources import builtin_rules
from api_helpers import AUTH

TEXT = builtin_rules("whole_body.aff").read_text()


def test_list_and_get(client) -> None:
    items = client.get("/v1/rulesets", headers=AUTH).json()["items"]
    assert [(r["name"], r["version"], r["default"]) for r in items] == [("whole_body", 1, True)]
    assert "Push" in items[0]["affordances"]
    r = client.get("/v1/rulesets/whole_body", headers=AUTH)
    assert r.status_code == 200
    assert r.headers["content-type"].startswith("text/plain")
    assert r.text == TEXT
    assert r.headers["etag"] == '"whole_body-v1"'


def test_put_bad_version_is_422_and_the_old_one_stays(client) -> None:
    bad = TEXT.replace("affordance Push is", "affordance Push iss", 1)
    r = client.put("/v1/rulesets/whole_body", headers=AUTH, content=bad)
    assert r.status_code == 422
    body = r.json()
    assert r.headers["content-type"] == "application/problem+json"
    loc = body["errors"][0]["location"]
    file, line, col = loc.rsplit(":", 2)
    assert file == "whole_body.aff" and int(line) > 0 and int(col) > 0
    assert loc in body["detail"]
    assert body["diagnostics"][0].startswith(loc)
    assert client.get("/v1/rulesets/whole_body", headers=AUTH).text == TEXT
    items = client.get("/v1/rulesets", headers=AUTH).json()["items"]
    assert items[0]["version"] == 1
    unknown = TEXT.replace(">= hold_min_height", ">= hold_min_heigth", 1)
    assert unknown != TEXT
    r = client.put("/v1/rulesets/whole_body", headers=AUTH, content=unknown)
    assert r.status_code == 422
    assert r.json()["errors"][0]["code"]


def test_put_good_version_replaces_and_is_used(client) -> None:
    changed = TEXT + "\n# a comment\n"
    r = client.put("/v1/rulesets/whole_body", headers=AUTH, content=changed)
    assert r.status_code == 200, r.text
    assert r.json()["version"] == 2 and r.json()["source"] == "api"
    assert client.get("/v1/rulesets/whole_body", headers=AUTH).text == changed
    service = client.app.state.service
    assert service.rules.get(service.db).version == 2
    again = client.put("/v1/rulesets/whole_body", headers=AUTH, content=changed)
    assert again.json()["version"] == 2  # the same text is no new version


def test_put_new_ruleset_with_include(client) -> None:
    text = 'include "table1.aff"\n'
    r = client.put("/v1/rulesets/mine", headers=AUTH, content=text)
    assert r.status_code == 201, r.text
    assert r.json()["default"] is False
    assert "Push" in r.json()["affordances"]
    names = [x["name"] for x in client.get("/v1/rulesets", headers=AUTH).json()["items"]]
    assert names == ["mine", "whole_body"]


def test_put_checks_name_and_body(client) -> None:
    assert client.put("/v1/rulesets/bad%20name", headers=AUTH, content="").status_code == 422
    assert client.put("/v1/rulesets/..", headers=AUTH, content="").status_code in (404, 422)
    r = client.put("/v1/rulesets/x", headers=AUTH, content=b"\xff\xfe")
    assert r.status_code == 422
    r = client.put("/v1/rulesets/x", headers=AUTH, content=b"#" * (1024 * 1024 + 1))
    assert r.status_code == 413


def test_seed_keeps_a_version_put_over_http(make_client, settings) -> None:
    client = make_client()
    client.put("/v1/rulesets/whole_body", headers=AUTH, content=TEXT + "\n# mine\n")
    client.__exit__(None, None, None)
    again = make_client()
    assert again.get("/v1/rulesets/whole_body", headers=AUTH).text.endswith("# mine\n")


def test_ontology_json_and_turtle(client) -> None:
    body = client.get("/v1/ontology", headers=AUTH).json()
    assert body["ruleset"] == "whole_body"
    by_name = {c["name"]: c for c in body["classes"]}
    assert by_name["Push"]["is_affordance"] is True
    assert by_name["Stabilization"]["parent"] == "Affordance"
    r = client.get("/v1/ontology?format=turtle", headers=AUTH)
    assert r.headers["content-type"].startswith("text/turtle")
    assert "afford:Push a owl:Class" in r.text
    assert client.get("/v1/ontology?format=xml", headers=AUTH).status_code == 422
    assert client.get("/v1/ontology?ruleset=none", headers=AUTH).status_code == 404
