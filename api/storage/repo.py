"""Repository functions: every query and update of the service, on a caller's session.

Rows become plain dicts here (the routers validate them into `afford.api.schemas` models).
"""

from __future__ import annotations

import base64
import datetime as dt
import functools
import json
from collections.abc import Iterable, Sequence
from dataclasses import dataclass
from typing import Any

from sqlalchemy import Float, Select, bindparam, delete, func, select, update
from sqlalchemy.engine import Connection
from sqlalchemy.orm import Session

from .models import Evidence, Hypothesis, Job, Primitive, Scene, utcnow

# -- cursors -----------------------------------------------------------------------------------


def encode_cursor(last_id: int) -> str:
    """Opaque keyset cursor: the last id of a page."""
    return base64.urlsafe_b64encode(json.dumps({"after": last_id}).encode()).decode().rstrip("=")


def decode_cursor(cursor: str | None) -> int | None:
    """The id after which a page starts; ValueError for a cursor this service did not make."""
    if not cursor:
        return None
    try:
        raw = base64.urlsafe_b64decode(cursor + "=" * (-len(cursor) % 4))
        after = json.loads(raw)["after"]
    except (ValueError, KeyError, TypeError):
        raise ValueError("not a cursor of this service (pass the 'next' of a page)") from None
    if not isinstance(after, int) or isinstance(after, bool) or after < 0:
        raise ValueError("not a cursor of this service (pass the 'next' of a page)")
    return after


def _page(rows: Sequence[Any], limit: int) -> tuple[Sequence[Any], str | None]:
    if len(rows) > limit:
        rows = rows[:limit]
        return rows, encode_cursor(rows[-1].id)
    return rows, None


def utc(t: dt.datetime | None) -> dt.datetime | None:
    if t is None:
        return None
    return t if t.tzinfo is not None else t.replace(tzinfo=dt.timezone.utc)


# -- scenes and jobs ---------------------------------------------------------------------------


def create_scene(
    s: Session,
    *,
    key: str,
    name: str,
    kind: str,
    input_path: str,
    options: dict[str, Any],
    ruleset: str | None,
) -> tuple[int, int]:
    """Register a scene and its queued extraction job in the caller's transaction."""
    scene = Scene(
        key=key, name=name, kind=kind, input_path=input_path, options=options, ruleset=ruleset
    )
    s.add(scene)
    s.flush()
    job = Job(scene_id=scene.id)
    s.add(job)
    s.flush()
    return scene.id, job.id


def scene_keys(s: Session) -> set[str]:
    return set(s.scalars(select(Scene.key)))


def scene_dict(scene: Scene, job_id: int | None) -> dict[str, Any]:
    summary = scene.summary or {}
    return {
        "id": scene.id,
        "name": scene.name,
        "kind": scene.kind,
        "state": scene.state,
        "job": job_id,
        "options": scene.options or {},
        "ruleset": scene.ruleset,
        "ruleset_version": scene.ruleset_version,
        "n_primitives": scene.n_primitives,
        "n_hypotheses": scene.n_hypotheses,
        "input": summary.get("input"),
        "up": summary.get("up"),
        "up_source": summary.get("up_source"),
        "timings_s": summary.get("timings_s"),
        "error": scene.error,
        "created_at": utc(scene.created_at),
    }


def get_scene(s: Session, scene_id: int) -> dict[str, Any] | None:
    scene = s.get(Scene, scene_id)
    if scene is None:
        return None
    job = s.scalar(select(func.max(Job.id)).where(Job.scene_id == scene_id))
    return scene_dict(scene, job)


def list_scenes(
    s: Session, *, after: int | None, limit: int, state: str | None = None
) -> tuple[list[dict[str, Any]], str | None]:
    q = select(Scene).order_by(Scene.id).limit(limit + 1)
    if after is not None:
        q = q.where(Scene.id > after)
    if state is not None:
        q = q.where(Scene.state == state)
    rows, nxt = _page(list(s.scalars(q)), limit)
    jobs = dict(
        s.execute(
            select(Job.scene_id, func.max(Job.id))
            .where(Job.scene_id.in_([r.id for r in rows]))
            .group_by(Job.scene_id)
        ).all()
    )
    return [scene_dict(r, jobs.get(r.id)) for r in rows], nxt


def scene_key(s: Session, scene_id: int) -> str | None:
    return s.scalar(select(Scene.key).where(Scene.id == scene_id))


def delete_scene(s: Session, scene_id: int) -> str | None:
    """Delete a scene and everything under it; returns its folder key (None if unknown)."""
    key = scene_key(s, scene_id)
    if key is None:
        return None
    hyp_ids = select(Hypothesis.id).where(Hypothesis.scene_id == scene_id)
    s.execute(delete(Evidence).where(Evidence.hypothesis_id.in_(hyp_ids)))
    s.execute(delete(Hypothesis).where(Hypothesis.scene_id == scene_id))
    s.execute(delete(Primitive).where(Primitive.scene_id == scene_id))
    s.execute(delete(Job).where(Job.scene_id == scene_id))
    s.execute(delete(Scene).where(Scene.id == scene_id))
    return key


def job_dict(job: Job) -> dict[str, Any]:
    return {
        "id": job.id,
        "scene": job.scene_id,
        "state": job.state,
        "stage": job.stage,
        "percent": round(float(job.percent), 2),
        "error": job.error,
        "created_at": utc(job.created_at),
        "started_at": utc(job.started_at),
        "finished_at": utc(job.finished_at),
    }


def get_job(s: Session, job_id: int) -> dict[str, Any] | None:
    job = s.get(Job, job_id)
    return None if job is None else job_dict(job)


@dataclass(frozen=True)
class ClaimedJob:
    job_id: int
    scene_id: int
    key: str
    input_path: str
    options: dict[str, Any]
    ruleset: str | None


def claim_next_job(s: Session) -> ClaimedJob | None:
    """Mark the oldest queued job running (in the caller's write transaction).

    Exactly one claimer gets each job, whatever the processes: on SQLite the write transactions
    are serial (`afford.api.storage.db.WriterLock`, ``BEGIN IMMEDIATE``); on PostgreSQL the row is
    locked and a concurrent claimer skips it (``FOR UPDATE SKIP LOCKED``) for the next one.
    """
    oldest = select(Job).where(Job.state == "queued").order_by(Job.id).limit(1)
    job = s.scalar(oldest.with_for_update(skip_locked=True))
    if job is None:
        return None
    done = s.execute(
        update(Job)
        .where(Job.id == job.id, Job.state == "queued")
        .values(state="running", started_at=utcnow(), stage="queued", percent=0.0)
    )
    if done.rowcount != 1:
        return None
    scene = s.get(Scene, job.scene_id)
    assert scene is not None
    scene.state = "running"
    return ClaimedJob(
        job.id, scene.id, scene.key, scene.input_path, dict(scene.options or {}), scene.ruleset
    )


def set_progress(s: Session, job_id: int, stage: str, percent: float) -> None:
    s.execute(update(Job).where(Job.id == job_id).values(stage=stage, percent=percent))


def requeue_interrupted(s: Session) -> int:
    """Jobs left running by a server that stopped: queued again. Returns how many."""
    n = s.execute(
        update(Job).where(Job.state == "running").values(state="queued", stage=None, percent=0.0)
    ).rowcount
    s.execute(update(Scene).where(Scene.state == "running").values(state="queued"))
    return int(n or 0)


def fail_job(s: Session, job_id: int, scene_id: int, error: str) -> None:
    s.execute(
        update(Job)
        .where(Job.id == job_id)
        .values(state="failed", error=error, finished_at=utcnow())
    )
    s.execute(update(Scene).where(Scene.id == scene_id).values(state="failed", error=error))


def _position(prim: dict[str, Any]) -> tuple[float, float, float]:
    params = prim.get("params", {})
    p = params.get("centroid") or params.get("center") or [0.0, 0.0, 0.0]
    return float(p[0] or 0.0), float(p[1] or 0.0), float(p[2] or 0.0)


def state_of(confidence: float, plan: dict[str, Any]) -> str:
    """``validated`` / ``refuted`` at the rule file's levels, else ``hypothesis``."""
    hi, lo = plan.get("validated_at"), plan.get("refuted_at")
    if hi is not None and confidence >= hi:
        return "validated"
    if lo is not None and confidence <= lo:
        return "refuted"
    return "hypothesis"


def store_result(
    s: Session,
    job_id: int,
    scene_id: int,
    doc: dict[str, Any],
    *,
    ruleset: str | None,
    ruleset_version: int | None,
) -> None:
    """Primitives, hypotheses and the scene summary of one extraction, and the job done."""
    prims = doc.get("primitives", [])
    hyps = doc.get("hypotheses", [])
    shapes: dict[int, str] = {}
    where: dict[int, tuple[float, float, float]] = {}
    now = utcnow()
    for p in prims:
        pos = _position(p)
        shapes[int(p["id"])], where[int(p["id"])] = p["type"], pos
        s.add(
            Primitive(
                scene_id=scene_id,
                index=int(p["id"]),
                type=p["type"],
                n_points=int(p["n_points"]),
                params=p.get("params", {}),
                cx=pos[0],
                cy=pos[1],
                cz=pos[2],
            )
        )
    for h in hyps:
        pid = int(h["primitive"])
        pos = where.get(pid, (0.0, 0.0, 0.0))
        conf = float(h["confidence"])
        plan = h.get("validation") or {}
        row = Hypothesis(
            scene_id=scene_id,
            key=str(h["id"]),
            affordance=h["affordance"],
            class_=h.get("class") or "",
            primitive=pid,
            shape=shapes.get(pid, "plane"),
            cx=pos[0],
            cy=pos[1],
            cz=pos[2],
            prior=conf,
            confidence=conf,
            state=state_of(conf, plan),
            rule=h.get("rule") or "",
            validation=plan,
            explanation=h.get("explanation") or [],
            n_evidence=0,
            version=1,
            updated_at=now,
        )
        row.item = item_of(row)
        s.add(row)
    summary = {k: doc.get(k) for k in ("schema", "input", "up", "up_source", "timings_s")}
    s.execute(
        update(Scene)
        .where(Scene.id == scene_id)
        .values(
            state="ready",
            summary=summary,
            n_primitives=len(prims),
            n_hypotheses=len(hyps),
            ruleset=ruleset,
            ruleset_version=ruleset_version,
            error=None,
        )
    )
    s.execute(
        update(Job)
        .where(Job.id == job_id)
        .values(state="done", stage="done", percent=100.0, finished_at=utcnow(), error=None)
    )


# -- primitives and hypotheses -----------------------------------------------------------------


def list_primitives(
    s: Session, scene_id: int, *, after: int | None, limit: int
) -> tuple[list[dict[str, Any]], str | None]:
    q = select(Primitive).where(Primitive.scene_id == scene_id).order_by(Primitive.id)
    if after is not None:
        q = q.where(Primitive.id > after)
    rows, nxt = _page(list(s.scalars(q.limit(limit + 1))), limit)
    return [
        {"id": r.index, "type": r.type, "n_points": r.n_points, "params": r.params} for r in rows
    ], nxt


_SCENE_RULESET = select(Scene.__table__.c.ruleset).where(Scene.__table__.c.id == bindparam("scene"))


def scene_ruleset(c: Connection | Session, scene_id: int) -> tuple[bool, str | None]:
    """(whether the scene exists, the rule set its hypotheses came from): one small query."""
    row = c.execute(_SCENE_RULESET, {"scene": scene_id}).first()
    return (False, None) if row is None else (True, row[0])


def hypothesis_dict(h: Hypothesis) -> dict[str, Any]:
    """The `HypothesisOut` fields of a row, computed from its columns (not the stored item)."""
    return {"id": h.id, **json.loads("{" + item_of(h))}


@dataclass(frozen=True)
class HypothesisFilter:
    """Filters of ``GET /v1/scenes/{id}/hypotheses`` (None: not filtered)."""

    affordance: str | None = None
    classes: Iterable[str] | None = None  # the class and its subclasses
    min_confidence: float | None = None
    state: str | None = None
    shape: str | None = None
    near: tuple[float, float, float] | None = None
    radius: float | None = None


def page_body(items: Sequence[str], next_cursor: str | None) -> bytes:
    """The JSON of a page, ``{"items": [...], "next": cursor or null}``, from its items' JSON."""
    return f'{{"items":[{",".join(items)}],"next":{json.dumps(next_cursor)}}}'.encode()


def list_hypotheses(
    c: Connection, scene_id: int, f: HypothesisFilter, *, after: int | None, limit: int
) -> tuple[list[str], str | None]:
    """One page of hypotheses, each already as JSON text (the shape of `HypothesisOut`).

    The hot read of the service: each row's item was serialised when the row was written
    (`hypothesis_item`), so a page is two columns per row joined as text: no row object, no
    model, no JSON encoding per request (and Core on a bare connection: no ORM session).
    """
    params: dict[str, Any] = {"scene": scene_id, "n": limit + 1}
    if f.affordance is not None:
        params["affordance"] = f.affordance.lower()
    if f.classes is not None:
        params["classes"] = list(f.classes)
    if f.min_confidence is not None:
        params["min_confidence"] = f.min_confidence
    if f.state is not None:
        params["state"] = f.state
    if f.shape is not None:
        params["shape"] = f.shape
    if f.near is not None and f.radius is not None:
        (x, y, z), r = f.near, f.radius
        params.update(x=x, y=y, z=z, r2=r * r)
        params.update(x0=x - r, x1=x + r, y0=y - r, y1=y + r, z0=z - r, z1=z + r)
    if after is not None:
        params["after"] = after
    q = _list_statement(frozenset(params))
    rows, nxt = _page(c.execute(q, params).all(), limit)
    return [f'{{"id":{i},{item}' for i, item in rows], nxt


_HYP = Hypothesis.__table__.c  # the Core columns of the hot read


@functools.cache
def _list_statement(names: frozenset[str]) -> Select:
    """The page query with the filters ``names`` as bound parameters, built once per set of
    filters (SQLAlchemy then finds its compiled form by the statement's memoised cache key)."""
    h, p = _HYP, bindparam
    q = select(h.id, h.item).where(h.scene_id == p("scene"))
    if "affordance" in names:
        q = q.where(func.lower(h.affordance) == p("affordance"))
    if "classes" in names:
        classes: Any = p("classes", expanding=True)
        q = q.where(h.affordance.in_(classes) | h["class"].in_(classes))
    if "min_confidence" in names:
        q = q.where(h.confidence >= p("min_confidence"))
    if "state" in names:
        q = q.where(h.state == p("state"))
    if "shape" in names:
        q = q.where(h.shape == p("shape"))
    if "r2" in names:
        x, y, z = p("x", type_=Float), p("y", type_=Float), p("z", type_=Float)
        q = q.where(
            h.cx.between(p("x0"), p("x1")),
            h.cy.between(p("y0"), p("y1")),
            h.cz.between(p("z0"), p("z1")),
            (h.cx - x) * (h.cx - x) + (h.cy - y) * (h.cy - y) + (h.cz - z) * (h.cz - z) <= p("r2"),
        )
    if "after" in names:
        q = q.where(h.id > p("after"))
    return q.order_by(h.id).limit(p("n"))


_COMPACT = json.JSONEncoder(separators=(",", ":"))


def hypothesis_item(
    *,
    key: str,
    scene_id: int,
    affordance: str,
    class_: str,
    primitive: int,
    shape: str,
    confidence: float,
    prior: float,
    state: str,
    rule: str,
    n_evidence: int,
    version: int,
    updated_at: dt.datetime,
    validation: dict[str, Any],
    **_: Any,
) -> str:
    """The `HypothesisOut` JSON of a row without its leading ``{"id":N,`` (ids come at insert).

    Stored in ``hypotheses.item`` whenever the row is written, so every field of the item must
    be an argument here: a write that changes one of them and not ``item`` would serve stale
    data (`item_of` is the one way the service computes it).
    """
    text = _COMPACT.encode(
        {
            "key": key,
            "scene": scene_id,
            "affordance": affordance,
            "class": class_,
            "primitive": primitive,
            "shape": shape,
            "confidence": confidence,
            "prior": prior,
            "state": state,
            "rule": rule,
            "n_evidence": n_evidence,
            "version": version,
            "updated_at": iso(updated_at),
            "validation": validation,
        }
    )
    return text[1:]


def item_of(h: Hypothesis) -> str:
    """`hypothesis_item` of an ORM row (after its fields were set)."""
    return hypothesis_item(
        key=h.key,
        scene_id=h.scene_id,
        affordance=h.affordance,
        class_=h.class_,
        primitive=h.primitive,
        shape=h.shape,
        confidence=h.confidence,
        prior=h.prior,
        state=h.state,
        rule=h.rule,
        n_evidence=h.n_evidence,
        version=h.version,
        updated_at=h.updated_at,
        validation=h.validation,
    )


def iso(t: dt.datetime | None) -> str | None:
    """ISO 8601 in UTC with ``Z``, as pydantic writes datetimes."""
    u = utc(t)
    return None if u is None else u.isoformat().replace("+00:00", "Z")


def evidence_dict(e: Evidence) -> dict[str, Any]:
    return {
        "id": e.id,
        "kind": e.kind,
        "decision": e.decision,
        "confidence_before": e.confidence_before,
        "confidence_after": e.confidence_after,
        "result": e.result,
        "created_at": utc(e.created_at),
    }


def get_hypothesis(s: Session, hypothesis_id: int) -> dict[str, Any] | None:
    h = s.get(Hypothesis, hypothesis_id)
    if h is None:
        return None
    out = hypothesis_dict(h)
    out["explanation"] = h.explanation
    evidence = s.scalars(
        select(Evidence).where(Evidence.hypothesis_id == hypothesis_id).order_by(Evidence.id)
    )
    out["evidence"] = [evidence_dict(e) for e in evidence]
    return out
