"""``POST /v1/hypotheses/{id}/validations``: a force series or a robot's own evidence updates
the hypothesis' confidence (``afford.validation``: decision, then a log-odds Bayes update)."""

from __future__ import annotations

from typing import Annotated, Any, Literal

from afford import validation as V
from afford.extract import jsonable
from fastapi import APIRouter, Header
from fastapi.responses import JSONResponse
from pydantic import BaseModel, ConfigDict, Field, model_validator
from sqlalchemy import Table, bindparam, insert, select, update
from starlette.concurrency import run_in_threadpool

from ..auth import Writer
from ..beliefs import belief_of
from ..deps import Id, ServiceDep
from ..problems import PROBLEM_RESPONSES, Problem, key_reused, not_found
from ..storage import repo
from ..storage.models import Evidence, Hypothesis, utcnow
from ..storage.updates import Answer, KeyReused, run_update

router = APIRouter(tags=["validations"], responses=PROBLEM_RESPONSES)
SCHEMA = "afford.validation/1"
MAX_SAMPLES = 1_000_000

Column = Annotated[list[float | None], Field(max_length=MAX_SAMPLES)]


class ValidationIn(BaseModel):
    """One validation trial: measured ``forces`` (the columns of ``afford validate``) or the
    ``evidence`` a robot computed itself (``strategy``, ``decision``, ``reason``, ...)."""

    model_config = ConfigDict(extra="forbid")
    forces: dict[str, Column] | None = Field(
        default=None, description="{'t': [s], 'fx', 'fy', 'fz': [N], optional 'tx', 'ty', 'tz'}"
    )
    evidence: dict[str, Any] | None = Field(
        default=None, description="an afford.validation Evidence record"
    )
    direction: tuple[float, float, float] | None = Field(
        default=None, description="push/pull direction (world frame); default the rule's"
    )
    frame: Literal["world", "sensor"] = "world"
    orientation: tuple[float, float, float, float] | None = Field(
        default=None, description="q_world_sensor as x, y, z, w (with frame 'sensor')"
    )
    sign: Literal["action", "reaction"] = "action"
    force_limit_n: float | None = Field(default=None, gt=0, allow_inf_nan=False)
    weight: float = Field(default=1.0, gt=0, le=1)

    @model_validator(mode="after")
    def _one_of(self) -> ValidationIn:
        if (self.forces is None) == (self.evidence is None):
            raise ValueError("send exactly one of 'forces' and 'evidence'")
        return self


class ValidationOut(BaseModel):
    """The ``afford.validation/1`` result."""

    model_config = ConfigDict(extra="allow")
    schema_: Literal["afford.validation/1"] = Field(alias="schema")
    hypothesis: str
    hypothesis_id: int
    strategy: str
    decision: str
    reason: str
    confidence_before: float
    confidence_after: float
    status_before: str
    status_after: str
    evidence: dict[str, Any]


def _evidence(body: ValidationIn, plan: dict[str, Any], key: str) -> V.Evidence:
    """Decide the trial (pure: no database)."""
    try:
        if body.evidence is not None:
            ev = V.Evidence.from_json(body.evidence, source="body.evidence")
            if ev.hypothesis not in (None, key):
                raise V.ValidationInputError(
                    f"body.evidence: field 'hypothesis' is {ev.hypothesis!r}, not {key!r}"
                )
            return ev
        series = V.ForceSeries.from_columns(body.forces or {}, source="body.forces")
        return V.validate(
            series,
            plan,
            direction=body.direction,
            frame=body.frame,
            q_world_sensor_xyzw=body.orientation,
            sign=body.sign,
            force_limit_n=body.force_limit_n,
            hypothesis=key,
            weight=body.weight,
        )
    except V.ValidationInputError as exc:
        raise Problem(422, "Invalid validation", str(exc)) from None


def _result(h: Any, ev: V.Evidence, before: V.Belief, after: V.Belief) -> dict[str, Any]:
    resist = ev.measure == "resistance"
    upd = after.history[-1]
    return jsonable(
        {
            "schema": SCHEMA,
            "hypothesis": h.key,
            "hypothesis_id": h.id,
            "scene": h.scene_id,
            "affordance": h.affordance,
            "primitive": h.primitive,
            "strategy": ev.strategy,
            "decision": ev.decision,
            "reason": ev.reason,
            "resistance_N": ev.value if resist else None,
            "threshold_N": ev.threshold if resist else None,
            "displacement_m": None if resist else ev.value,
            "threshold_m": None if resist else ev.threshold,
            "confidence_before": before.confidence,
            "confidence_after": after.confidence,
            "status_before": before.status,
            "status_after": after.status,
            "validated_at": after.validated_at,
            "refuted_at": after.refuted_at,
            "state": None,  # afford validate's --state file: here the database keeps it
            "log_likelihood_ratio": upd.log_likelihood_ratio,
            "counts": after.counts(),
            "evidence": ev.to_json(),
        }
    )


_HYP: Table = Hypothesis.__table__  # type: ignore[assignment]
_EVIDENCE: Table = Evidence.__table__  # type: ignore[assignment]
# what an update reads of the row it changes (not the explanation, the one big column)
_LOCKED = select(
    *(c for c in _HYP.c if c.name not in ("explanation", "item", "class")),
    _HYP.c["class"].label("class_"),
).where(_HYP.c.id == bindparam("id"))
# built once: the statements of every update, parameters bound at execution
_INSERT_EVIDENCE = insert(_EVIDENCE)
_UPDATE_HYPOTHESIS = update(_HYP).where(_HYP.c.id == bindparam("row"))  # SET: the other keys
_UPDATE_RESULT = update(_EVIDENCE).where(_EVIDENCE.c.id == bindparam("row"))
_PLAN = select(Hypothesis.validation, Hypothesis.key).where(Hypothesis.id == bindparam("id"))


def _post(service: Any, hypothesis_id: int, body: ValidationIn, key: str | None) -> Answer:
    route = f"POST /v1/hypotheses/{hypothesis_id}/validations"
    # a force series is decided before the write transaction (it may be long: the writers of
    # every process wait while a transaction runs); it needs the hypothesis' plan, read here.
    # A robot's own evidence is decided in the transaction, from the row it locks: one
    # connection, no read before.
    decided: list[Any] = []  # [plan, key, Evidence or the Problem deciding raised]
    if body.forces is not None:
        with service.db.read_rows() as c:
            found = c.execute(_PLAN, {"id": hypothesis_id}).first()
        if found is None:
            raise not_found("hypothesis", hypothesis_id)
        decided += [found.validation, found.key]
        try:
            decided.append(_evidence(body, *decided) if _strategy_of(found) else None)
        except Problem as exc:
            decided.append(exc)  # raised in the transaction, after the idempotency check

    def lock(s: Any) -> Any:
        row = s.connection().execute(service.db.lock(_LOCKED), {"id": hypothesis_id}).first()
        if row is None:
            raise not_found("hypothesis", hypothesis_id)
        return row

    def apply(s: Any, h: Any) -> Answer:
        if not _strategy_of(h):
            raise Problem(422, "Invalid validation", f"hypothesis {hypothesis_id} has no strategy")
        if decided and decided[:2] == [h.validation, h.key]:
            ev = decided[2]
            if isinstance(ev, Problem):
                raise ev
        else:  # a robot's evidence, or a plan that changed since it was read
            ev = _evidence(body, h.validation, h.key)
        c = s.connection()  # Core statements on it: no ORM execution per statement
        try:
            before = belief_of(c, h)
            after = V.update_confidence(before, ev)
        except V.ValidationInputError as exc:
            raise Problem(422, "Invalid validation", str(exc)) from None
        result = _result(h, ev, before, after)
        now = utcnow()
        evidence_id = c.execute(
            _INSERT_EVIDENCE,
            {
                "hypothesis_id": h.id,
                "kind": "forces" if body.forces is not None else "evidence",
                "decision": ev.decision,
                "confidence_before": before.confidence,
                "confidence_after": after.confidence,
                "log_likelihood_ratio": after.history[-1].log_likelihood_ratio,
                "evidence": jsonable(ev.to_json()),
                "result": result,
                "created_at": now,
            },
        ).inserted_primary_key[0]
        changed = {
            "confidence": after.confidence,
            "state": after.status,
            "n_evidence": h.n_evidence + 1,
            "version": h.version + 1,
            "updated_at": now,
        }
        item = repo.hypothesis_item(**{**h._asdict(), **changed})
        c.execute(_UPDATE_HYPOTHESIS, {"row": h.id, **changed, "item": item})
        result = {**result, "evidence_id": evidence_id, "version": changed["version"]}
        c.execute(_UPDATE_RESULT, {"row": evidence_id, "result": result})
        return Answer(201, result)

    try:
        return run_update(service.db, route=route, key=key, body=body, lock=lock, apply=apply)
    except KeyReused as exc:
        raise key_reused(exc.route) from None


def answer_response(answer: Answer, *, location: str) -> JSONResponse:
    """The answer as sent: its JSON body as it is (built from validated parts, or replayed as
    stored; not validated again against the response model, which documents it)."""
    headers = {"Location": location}
    if answer.replayed:
        headers["Idempotent-Replayed"] = "true"
    return JSONResponse(answer.body, status_code=answer.status, headers=headers)


def _strategy_of(row: Any) -> bool:
    return (row.validation or {}).get("strategy") is not None


@router.post(
    "/hypotheses/{hypothesis_id}/validations",
    status_code=201,
    response_model=ValidationOut,
    response_model_by_alias=True,
)
async def post_validation(
    hypothesis_id: Id,
    body: ValidationIn,
    service: ServiceDep,
    _: Writer,
    idempotency_key: Annotated[
        str | None,
        Header(max_length=128, description="a retry with the same key returns the first answer"),
    ] = None,
) -> Any:
    """Decide a validation trial and update the hypothesis' confidence (committed first).

    Returns the ``afford.validation/1`` result. With an ``Idempotency-Key``, a retry returns the
    first answer (header ``Idempotent-Replayed: true``) and is not counted again.
    """
    answer = await run_in_threadpool(_post, service, hypothesis_id, body, idempotency_key)
    return answer_response(answer, location=f"/v1/hypotheses/{hypothesis_id}")
