"""The fast path of ``GET /v1/scenes/{id}/hypotheses`` (afford.api.fast_read) answers as the route.

An unknown query parameter sends a request to the FastAPI route (which ignores it), so every
query below is asked twice, once on each path, and the answers must be byte-identical; the
requests the fast path must leave to the route (bad values, missing token, unknown scene) get
the route's own problem details.
"""

from __future__ import annotations

import pytest
from afford.api import fast_read
from api_helpers import AUTH


@pytest.fixture
def fast_calls(monkeypatch: pytest.MonkeyPatch) -> list[int]:
    """Scene ids of the pages the fast path answered."""
    calls: list[int] = []
    page = fast_read._page

    def counted(service, scene_id, args):
        body = page(service, scene_id, args)
        if body is not None:
            calls.append(scene_id)
        return body

    monkeypatch.setattr(fast_read, "_page", counted)
    return calls


QUERIES = [
    "",
    "?limit=7",
    "?limit=1000",
    "?affordance=push&limit=3",
    "?shape=sphere&state=hypothesis",
    "?min_confidence=0.4",
    "?min_confidence=1",
    "?affordance=Fly",  # empty page: the route answers
]


@pytest.mark.parametrize("query", QUERIES)
def test_same_bytes_as_the_route(client, seeded: int, fast_calls: list[int], query: str) -> None:
    url = f"/v1/scenes/{seeded}/hypotheses{query}"
    fast = client.get(url, headers=AUTH)
    slow = client.get(url + ("&" if query else "?") + "zz_unknown=1", headers=AUTH)
    assert fast.status_code == slow.status_code == 200
    assert fast.headers["content-type"] == slow.headers["content-type"] == "application/json"
    assert fast.content == slow.content
    assert fast_calls == ([seeded] if fast.json()["items"] else [])


def test_next_cursor_walks_on_the_fast_path(client, seeded: int, fast_calls: list[int]) -> None:
    url = f"/v1/scenes/{seeded}/hypotheses"
    first = client.get(url + "?limit=30", headers=AUTH).json()
    second = client.get(url, headers=AUTH, params={"limit": 30, "cursor": first["next"]}).json()
    whole = client.get(url + "?limit=60&zz=1", headers=AUTH).json()
    assert [h["id"] for h in first["items"] + second["items"]] == [h["id"] for h in whole["items"]]
    assert fast_calls == [seeded, seeded]


@pytest.mark.parametrize(
    ("query", "status", "field"),
    [
        ("?limit=0", 422, "query.limit"),
        ("?limit=1001", 422, "query.limit"),
        ("?limit=abc", 422, "query.limit"),
        ("?min_confidence=1.5", 422, "query.min_confidence"),
        ("?min_confidence=nan", 422, "query.min_confidence"),
        ("?state=unknown", 422, "query.state"),
        ("?cursor=garbage", 422, "query.cursor"),
        ("?affordance=" + "x" * 65, 422, "query.affordance"),
    ],
)
def test_bad_values_get_the_routes_problem(
    client, seeded: int, fast_calls: list[int], query: str, status: int, field: str
) -> None:
    r = client.get(f"/v1/scenes/{seeded}/hypotheses{query}", headers=AUTH)
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == "application/problem+json"
    assert r.json()["errors"][0]["field"] == field
    assert fast_calls == []


def test_token_and_scene_checks_stay_the_routes(client, seeded: int, fast_calls) -> None:
    url = f"/v1/scenes/{seeded}/hypotheses"
    assert client.get(url).status_code == 401
    wrong = client.get(url, headers={"Authorization": "Bearer nope"})
    assert wrong.status_code == 403
    assert client.get(url, headers={"Authorization": "Basic abc"}).status_code == 401
    missing = client.get(f"/v1/scenes/{seeded + 1000}/hypotheses", headers=AUTH)
    assert missing.status_code == 404 and "scene" in missing.json()["detail"]
    assert client.get("/v1/scenes/0/hypotheses", headers=AUTH).status_code == 422
    assert fast_calls == []


def test_public_read_needs_no_token(make_client, seeded: int) -> None:
    # seeded is in the database of `client`; a second app on the same settings reads it
    public = make_client(public_read=True)
    r = public.get(f"/v1/scenes/{seeded}/hypotheses?limit=5")
    assert r.status_code == 200 and len(r.json()["items"]) == 5
