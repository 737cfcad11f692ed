"""``GET /v1/ontology``: the affordance taxonomy of a rule set, as JSON or OWL (Turtle)."""

from __future__ import annotations

from typing import Annotated, Literal

from fastapi import APIRouter, Query, Response
from fastapi.responses import JSONResponse

from ..auth import Reader
from ..deps import ServiceDep
from ..problems import PROBLEM_RESPONSES, not_found
from ..rules import NAME_RE
from ..schemas import OntologyClass, OntologyOut

router = APIRouter(prefix="/ontology", tags=["ontology"], responses=PROBLEM_RESPONSES)


@router.get(
    "",
    response_model=OntologyOut,
    responses={200: {"content": {"text/turtle": {}}, "description": "classes (JSON or Turtle)"}},
)
def get_ontology(
    service: ServiceDep,
    _: Reader,
    format: Annotated[Literal["json", "turtle"], Query()] = "json",
    ruleset: Annotated[str | None, Query(max_length=64, pattern=NAME_RE.pattern)] = None,
) -> Response:
    """Classes of the (default) rule set's ontology; ``?format=turtle`` for OWL in Turtle."""
    compiled = service.rules.get(service.db, ruleset)
    if compiled is None:
        raise not_found("rule set", ruleset)
    onto = compiled.ruleset.ontology
    if format == "turtle":
        return Response(onto.to_turtle(), media_type="text/turtle; charset=utf-8")
    out = OntologyOut(
        ruleset=compiled.name,
        classes=[
            OntologyClass(
                name=c.name,
                parent=c.parent,
                is_affordance=c.is_affordance,
                shapes=list(c.shapes),
                attrs={k: (list(v) if isinstance(v, tuple) else v) for k, v in c.attrs.items()},
                source=c.source,
            )
            for c in onto.classes.values()
        ],
    )
    return JSONResponse(out.model_dump(mode="json"))
