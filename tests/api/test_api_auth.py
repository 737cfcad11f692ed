"""Bearer tokens: writes need one, reads too unless --public-read; 401 without, 403 wrong."""

from __future__ import annotations

import pytest
from api_helpers import AUTH

WRONG = {"Authorization": "Bearer not-the-token"}
PROBLEM = "application/problem+json"


@pytest.mark.parametrize(
    ("method", "path"),
    [
        ("get", "/v1/scenes"),
        ("get", "/v1/scenes/1"),
        ("get", "/v1/scenes/1/hypotheses"),
        ("get", "/v1/hypotheses/1"),
        ("get", "/v1/jobs/1"),
        ("get", "/v1/rulesets"),
        ("get", "/v1/ontology"),
        ("post", "/v1/scenes"),
        ("put", "/v1/rulesets/whole_body"),
        ("delete", "/v1/scenes/1"),
    ],
)
def test_401_without_and_403_with_a_wrong_token(client, method: str, path: str) -> None:
    r = client.request(method, path)
    assert r.status_code == 401
    assert r.headers["content-type"] == PROBLEM
    assert r.headers["www-authenticate"].startswith("Bearer")
    r = client.request(method, path, headers=WRONG)
    assert r.status_code == 403
    assert r.headers["content-type"] == PROBLEM
    r = client.request(method, path, headers={"Authorization": "Basic dXNlcjpwdw=="})
    assert r.status_code == 401


def test_public_read_opens_reads_only(make_client, seeded) -> None:
    client = make_client(public_read=True)
    assert client.get("/v1/rulesets").status_code == 200
    assert client.get(f"/v1/scenes/{seeded}/hypotheses").status_code == 200
    assert client.put("/v1/rulesets/x", content="").status_code == 401
    assert client.delete(f"/v1/scenes/{seeded}").status_code == 401
    assert client.delete(f"/v1/scenes/{seeded}", headers=WRONG).status_code == 403
    assert client.delete(f"/v1/scenes/{seeded}", headers=AUTH).status_code == 204


def test_no_token_configured_refuses_writes(make_client) -> None:
    client = make_client(token=None, public_read=True)
    r = client.delete("/v1/scenes/1", headers=AUTH)
    assert r.status_code == 403
    assert "no token configured" in r.json()["detail"]


def test_health_and_schema_need_no_token(client) -> None:
    assert client.get("/v1/health").status_code == 200
    assert client.get("/openapi.json").status_code == 200


def test_read_token(tmp_path, monkeypatch) -> None:
    from afford.api.errors import ServiceConfigError
    from afford.api.settings import read_token

    f = tmp_path / "token"
    f.write_text("  s3cret \n")
    assert read_token(f) == "s3cret"
    monkeypatch.setenv("AFFORD_TOKEN", "from-env")
    assert read_token(None) == "from-env"
    assert read_token(f) == "s3cret"  # the file wins
    f.write_text("\n")
    with pytest.raises(ServiceConfigError, match="empty"):
        read_token(f)
    with pytest.raises(ServiceConfigError, match="cannot read"):
        read_token(tmp_path / "missing")
