"""OACs: ``POST /v1/hypotheses/{id}/oac`` instantiates one from a validated hypothesis
(``afford.engine.oac``), ``POST /v1/oacs/{id}/outcomes`` counts an execution's outcome."""

from __future__ import annotations

from typing import Annotated, Any

from afford.engine import oac as O
from afford.extract import jsonable
from fastapi import APIRouter, Body, Header, Response
from pydantic import BaseModel, ConfigDict, Field
from sqlalchemy import select
from starlette.concurrency import run_in_threadpool

from ..auth import Reader, Writer
from ..beliefs import belief_of
from ..deps import Id, ServiceDep
from ..problems import PROBLEM_RESPONSES, Problem, key_reused, not_found
from ..storage.models import Hypothesis, Oac, OacOutcome, utcnow
from ..storage.repo import utc
from ..storage.updates import Answer, KeyReused, run_update, select_for_update

router = APIRouter(tags=["oacs"], responses=PROBLEM_RESPONSES)


class OacIn(BaseModel):
    """Optional overrides of the instantiation."""

    model_config = ConfigDict(extra="forbid")
    direction: tuple[float, float, float] | None = Field(
        default=None, description="force direction when the rule gives none (world frame)"
    )
    end_effectors: list[str] | None = Field(default=None, max_length=8)


class OutcomeIn(BaseModel):
    model_config = ConfigDict(extra="forbid")
    success: bool = Field(description="did executing the OAC produce the predicted effect?")
    note: str | None = Field(default=None, max_length=2000)


class OutcomeOut(BaseModel):
    id: int
    success: bool
    reliability_before: float
    reliability_after: float
    note: str | None
    created_at: Any


class OacOut(BaseModel):
    """An OAC resource: the ``afford.oac/1`` document and its outcomes so far."""

    id: int
    hypothesis_id: int
    reliability: float
    n_success: int
    n_failure: int
    version: int
    document: dict[str, Any] = Field(description="the afford.oac/1 document")
    outcomes: list[OutcomeOut] = []


def _oac_dict(s: Any, row: Oac) -> dict[str, Any]:
    outcomes = s.scalars(
        select(OacOutcome).where(OacOutcome.oac_id == row.id).order_by(OacOutcome.id)
    )
    return jsonable(
        {
            "id": row.id,
            "hypothesis_id": row.hypothesis_id,
            "reliability": row.reliability,
            "n_success": row.n_success,
            "n_failure": row.n_failure,
            "version": row.version,
            "document": row.document,
            "outcomes": [
                {
                    "id": o.id,
                    "success": o.success,
                    "reliability_before": o.reliability_before,
                    "reliability_after": o.reliability_after,
                    "note": o.note,
                    "created_at": utc(o.created_at).isoformat(),  # type: ignore[union-attr]
                }
                for o in outcomes
            ],
        }
    )


def _instantiate(service: Any, hypothesis_id: int, body: OacIn) -> tuple[int, dict[str, Any]]:
    with service.db.write() as s:
        h = s.scalar(select_for_update(service.db, Hypothesis, hypothesis_id))
        if h is None:
            raise not_found("hypothesis", hypothesis_id)
        existing = s.scalar(select(Oac).where(Oac.hypothesis_id == h.id).order_by(Oac.id))
        if existing is not None:
            return 200, _oac_dict(s, existing)
        doc = {
            "id": h.key,
            "affordance": h.affordance,
            "class": h.class_,
            "primitive": h.primitive,
            "rule": h.rule,
            "validation": h.validation,
        }
        try:
            belief = belief_of(s, h)
            oac = O.instantiate(
                doc, belief, direction=body.direction, end_effectors=body.end_effectors
            )
        except O.OACRefused as exc:
            raise Problem(
                409, "Hypothesis not validated", exc.reason, hypothesis_state=exc.status
            ) from None
        except (O.OACInputError, ValueError) as exc:
            raise Problem(422, "Invalid OAC request", str(exc)) from None
        row = Oac(
            hypothesis_id=h.id,
            document=jsonable(oac.to_json()),
            reliability=oac.reliability.mean,
            created_at=utcnow(),
        )
        s.add(row)
        s.flush()
        return 201, _oac_dict(s, row)


@router.post(
    "/hypotheses/{hypothesis_id}/oac",
    status_code=201,
    response_model=OacOut,
    responses={409: {"description": "the hypothesis is not validated (the reason says why)"}},
)
async def post_oac(
    hypothesis_id: Id,
    response: Response,
    service: ServiceDep,
    _: Writer,
    body: Annotated[OacIn | None, Body()] = None,
) -> Any:
    """Instantiate the OAC of a validated hypothesis: 201 with it (200 with the one it already
    has), or 409 with the reason (not validated, refuted, no evidence yet)."""
    status, out = await run_in_threadpool(_instantiate, service, hypothesis_id, body or OacIn())
    response.status_code = status
    response.headers["Location"] = f"/v1/oacs/{out['id']}"
    return out


@router.get("/oacs/{oac_id}", response_model=OacOut)
def get_oac(oac_id: Id, service: ServiceDep, _: Reader) -> Any:
    """An OAC with its outcomes, oldest first."""
    with service.db.read() as s:
        row = s.get(Oac, oac_id)
        if row is None:
            raise not_found("OAC", oac_id)
        return _oac_dict(s, row)


def _outcome(service: Any, oac_id: int, body: OutcomeIn, key: str | None) -> Answer:
    route = f"POST /v1/oacs/{oac_id}/outcomes"

    def lock(s: Any) -> Oac:
        row = s.scalar(select_for_update(service.db, Oac, oac_id))
        if row is None:
            raise not_found("OAC", oac_id)
        return row

    def apply(s: Any, row: Oac) -> Answer:
        before = O.OAC.from_json(row.document, source=f"oac {oac_id}")
        after = before.with_outcome(body.success)
        s.add(
            OacOutcome(
                oac_id=row.id,
                success=body.success,
                reliability_before=before.reliability.mean,
                reliability_after=after.reliability.mean,
                note=body.note,
                created_at=utcnow(),
            )
        )
        row.document = jsonable(after.to_json())
        row.reliability = after.reliability.mean
        row.n_success, row.n_failure = after.reliability.successes, after.reliability.failures
        row.version += 1
        s.flush()
        return Answer(201, _oac_dict(s, row))

    try:
        return run_update(
            service.db,
            route=route,
            key=key,
            body=body,
            lock=lock,
            apply=apply,
        )
    except KeyReused as exc:
        raise key_reused(exc.route) from None


@router.post("/oacs/{oac_id}/outcomes", status_code=201, response_model=OacOut)
async def post_outcome(
    oac_id: Id,
    body: OutcomeIn,
    response: Response,
    service: ServiceDep,
    _: Writer,
    idempotency_key: Annotated[str | None, Header(max_length=128)] = None,
) -> Any:
    """Count one execution's outcome: the OAC's reliability (Beta posterior mean) moves."""
    answer = await run_in_threadpool(_outcome, service, oac_id, body, idempotency_key)
    response.status_code = answer.status
    if answer.replayed:
        response.headers["Idempotent-Replayed"] = "true"
    return answer.body
