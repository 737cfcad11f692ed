"""Listing hypotheses: filters, ontology classes, ``near`` + ``radius``, cursors."""

from __future__ import annotations

import math

import pytest
from afford.api.schemas import HypothesisPage
from api_helpers import AUTH


def all_items(client, scene: int, **params) -> list[dict]:
    """Every page of a listing, following ``next``."""
    items, cursor = [], None
    for _ in range(100):
        q = dict(params, **({"cursor": cursor} if cursor else {}))
        r = client.get(f"/v1/scenes/{scene}/hypotheses", headers=AUTH, params=q)
        assert r.status_code == 200, r.text
        page = r.json()
        HypothesisPage.model_validate(page)  # the documented response model
        items += page["items"]
        cursor = page["next"]
        if cursor is None:
            return items
    raise AssertionError("too many pages")


def test_pages_cover_everything_once(client, seeded: int) -> None:
    everything = all_items(client, seeded, limit=1000)
    assert len(everything) == 80
    paged = all_items(client, seeded, limit=7)
    assert [h["id"] for h in paged] == [h["id"] for h in everything]
    first = client.get(f"/v1/scenes/{seeded}/hypotheses?limit=7", headers=AUTH).json()
    assert len(first["items"]) == 7 and first["next"]
    last = client.get(f"/v1/scenes/{seeded}/hypotheses?limit=80", headers=AUTH).json()
    assert last["next"] is None


@pytest.mark.parametrize("cursor", ["garbage", "eyJhZnRlciI6ICJ4In0", "e30"])
def test_bad_cursor(client, seeded: int, cursor: str) -> None:
    r = client.get(f"/v1/scenes/{seeded}/hypotheses", headers=AUTH, params={"cursor": cursor})
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"] == "query.cursor"


def test_affordance_and_shape_filters(client, seeded: int) -> None:
    push = all_items(client, seeded, affordance="Push")
    assert push and {h["affordance"] for h in push} == {"Push"}
    assert all_items(client, seeded, affordance="push") == push  # case-insensitive
    spheres = all_items(client, seeded, shape="sphere")
    assert spheres and {h["shape"] for h in spheres} == {"sphere"}
    both = all_items(client, seeded, affordance="Push", shape="sphere")
    assert {h["id"] for h in both} == {h["id"] for h in push} & {h["id"] for h in spheres}
    assert all_items(client, seeded, affordance="Fly") == []


def test_class_includes_subclasses(client, seeded: int) -> None:
    from afford.engine import load_rules
    from afford.resources import builtin_rules

    onto = load_rules(builtin_rules()).ontology
    everything = all_items(client, seeded, limit=1000)
    for cls in ("Stabilization", "Manipulation", "Affordance", "Push"):
        names = {cls, *onto.subclasses(cls)}
        want = [h["id"] for h in everything if h["affordance"] in names or h["class"] in names]
        got = [h["id"] for h in all_items(client, seeded, **{"class": cls})]
        assert got == want, cls
        assert got
    assert len(all_items(client, seeded, **{"class": "Affordance"})) == len(everything)
    r = client.get(f"/v1/scenes/{seeded}/hypotheses?class=Nope", headers=AUTH)
    assert r.status_code == 422
    assert "Stabilization" in r.json()["detail"]  # names the known classes


def test_confidence_and_state_filters(client, seeded: int) -> None:
    everything = all_items(client, seeded, limit=1000)
    priors = sorted({h["confidence"] for h in everything})
    cut = priors[len(priors) // 2]
    got = all_items(client, seeded, min_confidence=cut)
    assert [h["id"] for h in got] == [h["id"] for h in everything if h["confidence"] >= cut]
    assert all_items(client, seeded, state="hypothesis") == everything
    assert all_items(client, seeded, state="validated") == []
    r = client.get(f"/v1/scenes/{seeded}/hypotheses?state=maybe", headers=AUTH)
    assert r.status_code == 422


def test_near_and_radius(client, seeded: int) -> None:
    from afford.api.storage.seed import synthetic_primitives

    prims = {p.id: p for p in synthetic_primitives(50)}

    def centre(pid: int) -> tuple[float, float, float]:
        p = prims[pid]
        return getattr(p, "centroid", None) or p.center

    everything = all_items(client, seeded, limit=1000)
    near, radius = (4.0, 2.0, 0.5), 1.2
    want = [h["id"] for h in everything if math.dist(centre(h["primitive"]), near) <= radius]
    got = all_items(client, seeded, near="4,2,0.5", radius=radius)
    assert [h["id"] for h in got] == want
    assert 0 < len(want) < len(everything)
    for bad in ({"near": "1,2"}, {"near": "a,b,c"}, {"near": "1,2,3"}, {"radius": 2}):
        r = client.get(f"/v1/scenes/{seeded}/hypotheses", headers=AUTH, params=bad)
        assert r.status_code == 422, bad
    r = client.get(f"/v1/scenes/{seeded}/hypotheses?near=1,2,3&radius=-1", headers=AUTH)
    assert r.status_code == 422
