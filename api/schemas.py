"""Request and response models (pydantic v2) of the HTTP API; storage models stay apart."""

from __future__ import annotations

import datetime as dt
from typing import Any, Literal

from pydantic import BaseModel, ConfigDict, Field

JobState = Literal["queued", "running", "done", "failed"]
SceneState = Literal["queued", "running", "ready", "failed"]
HypothesisState = Literal["hypothesis", "validated", "refuted"]
Shape = Literal["plane", "cylinder", "sphere"]


class _Out(BaseModel):
    model_config = ConfigDict(frozen=True)


class ProblemOut(_Out):
    """RFC 9457 problem details (``application/problem+json``)."""

    model_config = ConfigDict(frozen=True, extra="allow", title="Problem")
    type: str = "about:blank"
    title: str
    status: int
    detail: str | None = None
    instance: str | None = None


class Health(_Out):
    status: Literal["ok"]
    version: str
    database: Literal["sqlite", "postgresql"]
    schema_revision: str


class SceneCreated(_Out):
    id: int = Field(description="the new scene's id")
    job: int = Field(description="the extraction job's id: poll GET /v1/jobs/{job}")


class JobOut(_Out):
    id: int
    scene: int
    state: JobState
    stage: str | None = Field(description="current stage of run_extract (load, voxel, ...)")
    percent: float = Field(description="completion of the current stage, 0-100")
    error: str | None = Field(description="why the job failed (state failed)")
    created_at: dt.datetime
    started_at: dt.datetime | None
    finished_at: dt.datetime | None


class SceneOut(_Out):
    id: int
    name: str = Field(description="name of the uploaded file")
    kind: Literal["cloud", "folder"]
    state: SceneState
    job: int | None
    options: dict[str, Any] = Field(
        description="up, scale, seed, path, clutter as given at upload (path and clutter only "
        "when given: absent, extraction takes the defaults, path auto with clutter)"
    )
    ruleset: str | None
    ruleset_version: int | None
    n_primitives: int
    n_hypotheses: int
    input: dict[str, Any] | None = Field(description="the afford.extract/1 'input' block")
    up: list[float] | None
    up_source: str | None
    timings_s: dict[str, float] | None
    error: str | None
    created_at: dt.datetime


class ScenePage(_Out):
    items: list[SceneOut]
    next: str | None


class PrimitiveOut(_Out):
    """A primitive as in afford.extract/1."""

    id: int
    type: Shape
    n_points: int
    params: dict[str, Any]


class PrimitivePage(_Out):
    items: list[PrimitiveOut]
    next: str | None


class HypothesisOut(_Out):
    """A hypothesis as in afford.extract/1 (``key`` is that document's id) with its state."""

    model_config = ConfigDict(frozen=True, populate_by_name=True)
    id: int = Field(description="service-wide id: GET /v1/hypotheses/{id}")
    key: str = Field(description="the hypothesis' id in afford.extract/1, e.g. support-0")
    scene: int
    affordance: str
    class_: str = Field(alias="class", serialization_alias="class")
    primitive: int
    shape: Shape
    confidence: float
    prior: float
    state: HypothesisState
    rule: str
    validation: dict[str, Any]
    n_evidence: int
    version: int = Field(description="+1 with every committed update")
    updated_at: dt.datetime


class HypothesisPage(_Out):
    items: list[HypothesisOut]
    next: str | None = Field(description="cursor of the next page (pass as ?cursor=), or null")


class EvidenceOut(_Out):
    id: int
    kind: str
    decision: str | None
    confidence_before: float
    confidence_after: float
    result: dict[str, Any]
    created_at: dt.datetime


class HypothesisDetail(HypothesisOut):
    explanation: list[dict[str, Any]] = Field(
        description="each condition of the rule: measured value, threshold, margin, passed"
    )
    evidence: list[EvidenceOut] = Field(description="the history, oldest first")


class Diagnostic(_Out):
    location: str = Field(description="file:line:col")
    severity: str
    code: str
    message: str
    text: str = Field(description="the diagnostic with its source line and caret")


class RulesetOut(_Out):
    name: str
    version: int
    sha256: str
    source: Literal["file", "api"]
    default: bool = Field(description="extraction uses it when an upload names none")
    affordances: list[str]
    updated_at: dt.datetime
    warnings: list[Diagnostic] = []


class RulesetList(_Out):
    items: list[RulesetOut]


class OntologyClass(_Out):
    name: str
    parent: str | None
    is_affordance: bool
    shapes: list[str]
    attrs: dict[str, Any]
    source: str


class OntologyOut(_Out):
    ruleset: str
    classes: list[OntologyClass]
