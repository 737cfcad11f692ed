"""SQLAlchemy 2 models of the service: one module imports every table (configure_mappers safe).

Bulk arrays (points, labels) and uploads never enter the database: they are files under the
``--data`` folder, referenced by ``Scene.key`` (the scene's folder name, a random hex string).
"""

from __future__ import annotations

import datetime as dt
from typing import Any

from sqlalchemy import (
    JSON,
    Boolean,
    DateTime,
    Float,
    ForeignKey,
    Index,
    Integer,
    String,
    Text,
    UniqueConstraint,
)
from sqlalchemy.orm import DeclarativeBase, Mapped, mapped_column


def utcnow() -> dt.datetime:
    """Timezone-aware now, UTC."""
    return dt.datetime.now(dt.timezone.utc)


class Base(DeclarativeBase):
    """Declarative base; ``Base.metadata`` is what Alembic migrates."""


class Scene(Base):
    __tablename__ = "scenes"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    key: Mapped[str] = mapped_column(String(32), unique=True)  # folder under DATA/scenes
    name: Mapped[str] = mapped_column(String(255))  # the uploaded file's name (display only)
    kind: Mapped[str] = mapped_column(String(16))  # "cloud" | "folder"
    input_path: Mapped[str] = mapped_column(String(255))  # relative to the scene folder
    state: Mapped[str] = mapped_column(String(16), default="queued")
    options: Mapped[dict[str, Any]] = mapped_column(JSON, default=dict)  # up, scale, seed
    ruleset: Mapped[str | None] = mapped_column(String(64), nullable=True)
    ruleset_version: Mapped[int | None] = mapped_column(Integer, nullable=True)
    summary: Mapped[dict[str, Any] | None] = mapped_column(JSON, nullable=True)
    n_primitives: Mapped[int] = mapped_column(Integer, default=0)
    n_hypotheses: Mapped[int] = mapped_column(Integer, default=0)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Job(Base):
    __tablename__ = "jobs"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    scene_id: Mapped[int] = mapped_column(ForeignKey("scenes.id", ondelete="CASCADE"), index=True)
    state: Mapped[str] = mapped_column(String(16), default="queued", index=True)
    stage: Mapped[str | None] = mapped_column(String(32), nullable=True)
    percent: Mapped[float] = mapped_column(Float, default=0.0)
    error: Mapped[str | None] = mapped_column(Text, nullable=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    started_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)
    finished_at: Mapped[dt.datetime | None] = mapped_column(DateTime(timezone=True), nullable=True)


class Primitive(Base):
    __tablename__ = "primitives"
    __table_args__ = (UniqueConstraint("scene_id", "index", name="uq_primitive_scene_index"),)

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    scene_id: Mapped[int] = mapped_column(ForeignKey("scenes.id", ondelete="CASCADE"), index=True)
    index: Mapped[int] = mapped_column(Integer)  # the primitive's id in afford.extract/1
    type: Mapped[str] = mapped_column(String(16))
    n_points: Mapped[int] = mapped_column(Integer)
    params: Mapped[dict[str, Any]] = mapped_column(JSON)
    cx: Mapped[float] = mapped_column(Float)
    cy: Mapped[float] = mapped_column(Float)
    cz: Mapped[float] = mapped_column(Float)


class Hypothesis(Base):
    __tablename__ = "hypotheses"
    __table_args__ = (
        UniqueConstraint("scene_id", "key", name="uq_hypothesis_scene_key"),
        Index("ix_hypotheses_scene_affordance", "scene_id", "affordance"),
    )

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    scene_id: Mapped[int] = mapped_column(ForeignKey("scenes.id", ondelete="CASCADE"), index=True)
    key: Mapped[str] = mapped_column(String(96))  # "support-0": the afford.extract/1 id
    affordance: Mapped[str] = mapped_column(String(64))
    class_: Mapped[str] = mapped_column("class", String(64))
    primitive: Mapped[int] = mapped_column(Integer)  # primitive id within the scene
    shape: Mapped[str] = mapped_column(String(16))
    cx: Mapped[float] = mapped_column(Float)
    cy: Mapped[float] = mapped_column(Float)
    cz: Mapped[float] = mapped_column(Float)
    prior: Mapped[float] = mapped_column(Float)
    confidence: Mapped[float] = mapped_column(Float)
    state: Mapped[str] = mapped_column(String(16))
    rule: Mapped[str] = mapped_column(String(255))
    validation: Mapped[dict[str, Any]] = mapped_column(JSON)  # the rules' validation plan
    explanation: Mapped[list[Any]] = mapped_column(JSON)
    n_evidence: Mapped[int] = mapped_column(Integer, default=0)
    version: Mapped[int] = mapped_column(Integer, default=1)  # +1 per committed update
    updated_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)
    # the list item (HypothesisOut) as JSON text without its leading '{"id":N,': written with
    # every change of the row (`afford.api.storage.repo.hypothesis_item`), read as is
    item: Mapped[str] = mapped_column(Text, server_default="")


class Evidence(Base):
    __tablename__ = "evidence"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    hypothesis_id: Mapped[int] = mapped_column(
        ForeignKey("hypotheses.id", ondelete="CASCADE"), index=True
    )
    kind: Mapped[str] = mapped_column(String(32))  # "forces" | "evidence"
    decision: Mapped[str | None] = mapped_column(String(16), nullable=True)
    confidence_before: Mapped[float] = mapped_column(Float)
    confidence_after: Mapped[float] = mapped_column(Float)
    log_likelihood_ratio: Mapped[float] = mapped_column(Float)
    evidence: Mapped[dict[str, Any]] = mapped_column(JSON)  # afford.validation Evidence.to_json
    result: Mapped[dict[str, Any]] = mapped_column(JSON)  # the afford.validation/1 document
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Oac(Base):
    __tablename__ = "oacs"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    hypothesis_id: Mapped[int] = mapped_column(
        ForeignKey("hypotheses.id", ondelete="CASCADE"), index=True
    )
    document: Mapped[dict[str, Any]] = mapped_column(JSON)  # the afford.oac/1 document
    reliability: Mapped[float] = mapped_column(Float)
    n_success: Mapped[int] = mapped_column(Integer, default=0)
    n_failure: Mapped[int] = mapped_column(Integer, default=0)
    version: Mapped[int] = mapped_column(Integer, default=1)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class OacOutcome(Base):
    __tablename__ = "oac_outcomes"

    id: Mapped[int] = mapped_column(Integer, primary_key=True)
    oac_id: Mapped[int] = mapped_column(ForeignKey("oacs.id", ondelete="CASCADE"), index=True)
    success: Mapped[bool] = mapped_column(Boolean)
    reliability_before: Mapped[float] = mapped_column(Float)
    reliability_after: Mapped[float] = mapped_column(Float)
    note: Mapped[str | None] = mapped_column(Text, nullable=True)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class IdempotencyRecord(Base):
    """The first answer to a request sent with an ``Idempotency-Key`` header."""

    __tablename__ = "idempotency_keys"

    key: Mapped[str] = mapped_column(String(128), primary_key=True)
    route: Mapped[str] = mapped_column(String(255))  # "POST /v1/hypotheses/7/validations"
    request_sha256: Mapped[str] = mapped_column(String(64))
    status: Mapped[int] = mapped_column(Integer)
    response: Mapped[dict[str, Any]] = mapped_column(JSON)
    created_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


class Ruleset(Base):
    __tablename__ = "rulesets"

    name: Mapped[str] = mapped_column(String(64), primary_key=True)
    version: Mapped[int] = mapped_column(Integer, default=1)
    text: Mapped[str] = mapped_column(Text)
    sha256: Mapped[str] = mapped_column(String(64))
    source: Mapped[str] = mapped_column(String(16))  # "file" (seeded from --rules) | "api" (PUT)
    updated_at: Mapped[dt.datetime] = mapped_column(DateTime(timezone=True), default=utcnow)


__all__ = [
    "Base",
    "Evidence",
    "Hypothesis",
    "IdempotencyRecord",
    "Job",
    "Oac",
    "OacOutcome",
    "Primitive",
    "Ruleset",
    "Scene",
    "utcnow",
]
