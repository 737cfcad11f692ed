"""Hypotheses of a scene (filtered, paged) and one hypothesis with explanation and evidence."""

from __future__ import annotations

import math
from typing import Annotated

from fastapi import APIRouter, Query, Response

from ..auth import Reader
from ..deps import Id, PageDep, ServiceDep
from ..problems import PROBLEM_RESPONSES, Problem, field_error, not_found
from ..schemas import HypothesisDetail, HypothesisPage, HypothesisState, Shape
from ..storage import repo

router = APIRouter(tags=["hypotheses"], responses=PROBLEM_RESPONSES)
#: The longest ``?affordance=`` and ``?class=`` accepted.
NAME_MAX_CHARS = 64


def _bad(field: str, message: str) -> Problem:
    return field_error(f"query.{field}", message)


def _near(text: str) -> tuple[float, float, float]:
    try:
        vec = tuple(float(v) for v in text.split(","))
    except ValueError:
        vec = ()
    if len(vec) != 3 or not all(math.isfinite(v) for v in vec):
        raise _bad("near", f"expected three numbers X,Y,Z (metres), got {text!r}")
    return vec  # type: ignore[return-value]


@router.get("/scenes/{scene_id}/hypotheses", response_model=HypothesisPage)
def list_hypotheses(
    scene_id: Id,
    page: PageDep,
    service: ServiceDep,
    _: Reader,
    affordance: Annotated[
        str | None, Query(max_length=NAME_MAX_CHARS, description="e.g. Push")
    ] = None,
    class_: Annotated[
        str | None,
        Query(
            alias="class",
            max_length=NAME_MAX_CHARS,
            description="a class of the ontology and its subclasses",
        ),
    ] = None,
    min_confidence: Annotated[float | None, Query(ge=0.0, le=1.0, allow_inf_nan=False)] = None,
    state: HypothesisState | None = None,
    shape: Shape | None = None,
    near: Annotated[
        str | None, Query(max_length=100, description="X,Y,Z in metres (world frame)")
    ] = None,
    radius: Annotated[
        float | None, Query(gt=0.0, le=1e6, allow_inf_nan=False, description="metres")
    ] = None,
) -> HypothesisPage:
    """Hypotheses of a scene, by id; ``next`` is the cursor of the next page.

    ``near`` + ``radius`` keep the hypotheses whose primitive's centre (plane centroid,
    cylinder or sphere centre) lies within ``radius`` metres of ``near``.
    """
    if (near is None) != (radius is None):
        raise _bad("near" if near is None else "radius", "near and radius go together")
    point = _near(near) if near is not None else None
    with service.db.read_rows() as c:
        classes = None
        if class_ is not None:
            exists, ruleset = repo.scene_ruleset(c, scene_id)
            if not exists:
                raise not_found("scene", scene_id)
            compiled = service.rules.get(service.db, ruleset)
            onto = compiled.ruleset.ontology if compiled is not None else None
            if onto is None or class_ not in onto:
                known = ", ".join(sorted(onto.classes)) if onto is not None else ""
                raise _bad("class", f"no class {class_!r} in the ontology (classes: {known})")
            classes = [class_, *onto.subclasses(class_)]
        filt = repo.HypothesisFilter(
            affordance=affordance,
            classes=classes,
            min_confidence=min_confidence,
            state=state,
            shape=shape,
            near=point,
            radius=radius,
        )
        items, nxt = repo.list_hypotheses(c, scene_id, filt, after=page.after, limit=page.limit)
        # a hypothesis belongs to a scene that exists: look the scene up only for an empty page
        if not items and class_ is None and not repo.scene_ruleset(c, scene_id)[0]:
            raise not_found("scene", scene_id)
    return Response(repo.page_body(items, nxt), media_type="application/json")  # type: ignore[return-value]


@router.get("/hypotheses/{hypothesis_id}", response_model=HypothesisDetail)
def get_hypothesis(hypothesis_id: Id, service: ServiceDep, _: Reader) -> HypothesisDetail:
    """One hypothesis with its explanation (conditions, values, margins) and evidence history."""
    with service.db.read() as s:
        out = repo.get_hypothesis(s, hypothesis_id)
    if out is None:
        raise not_found("hypothesis", hypothesis_id)
    return HypothesisDetail.model_validate(out)
