"""Rule sets: list, read the text, replace it (checked first)."""

from __future__ import annotations

from typing import Annotated, Any

from fastapi import APIRouter, Path, Request, Response
from sqlalchemy import select
from starlette.concurrency import run_in_threadpool

from ..auth import Reader, Writer
from ..deps import Service, ServiceDep
from ..problems import PROBLEM_RESPONSES, Problem, not_found
from ..rules import NAME_RE, Compiled, sha256
from ..schemas import Diagnostic, RulesetList, RulesetOut
from ..storage.models import Ruleset, utcnow
from ..storage.repo import utc

router = APIRouter(prefix="/rulesets", tags=["rulesets"], responses=PROBLEM_RESPONSES)
MAX_RULES_BYTES = 1024 * 1024
Name = Annotated[str, Path(max_length=64, pattern=NAME_RE.pattern)]


def _diag(d: Any) -> Diagnostic:
    return Diagnostic(
        location=f"{d.file}:{d.line}:{d.col}",
        severity=d.severity,
        code=d.code,
        message=d.message,
        text=str(d),
    )


def _out(row: Ruleset, compiled: Compiled | None, default: str | None, warnings=()) -> RulesetOut:
    return RulesetOut(
        name=row.name,
        version=row.version,
        sha256=row.sha256,
        source=row.source,  # type: ignore[arg-type]
        default=row.name == default,
        affordances=[a.name for a in compiled.ruleset.affordances] if compiled else [],
        updated_at=utc(row.updated_at),
        warnings=[_diag(d) for d in warnings],
    )


@router.get("", response_model=RulesetList)
def list_rulesets(service: ServiceDep, _: Reader) -> RulesetList:
    """Every rule set with its version; ``default`` marks the one uploads use."""
    with service.db.read() as s:
        rows = list(s.scalars(select(Ruleset).order_by(Ruleset.name)))
    items = [_out(r, service.rules.get(service.db, r.name), service.rules.default) for r in rows]
    return RulesetList(items=items)


@router.get(
    "/{name}",
    response_class=Response,
    responses={200: {"content": {"text/plain": {}}, "description": "the rule file"}},
)
def get_ruleset(name: Name, service: ServiceDep, _: Reader) -> Response:
    """The rule set's text (``ETag``: its version)."""
    with service.db.read() as s:
        row = s.get(Ruleset, name)
    if row is None:
        raise not_found("rule set", name)
    return Response(
        row.text,
        media_type="text/plain; charset=utf-8",
        headers={"ETag": f'"{row.name}-v{row.version}"', "X-Ruleset-Version": str(row.version)},
    )


def _store(service: Service, name: str, text: str) -> tuple[Ruleset, bool]:
    """Write rule set ``name`` (a new version if its text changed): (the row, whether new)."""
    with service.db.write() as s:
        row = s.get(Ruleset, name)
        created = row is None
        if row is None:
            row = Ruleset(name=name, version=1, text=text, sha256=sha256(text), source="api")
            s.add(row)
        elif row.text != text:
            row.text, row.sha256, row.source = text, sha256(text), "api"
            row.version += 1
            row.updated_at = utcnow()
        s.flush()
        if row.updated_at is None:
            row.updated_at = utcnow()
    return row, created


@router.put(
    "/{name}",
    response_model=RulesetOut,
    openapi_extra={
        "requestBody": {
            "required": True,
            "content": {"text/plain": {"schema": {"type": "string"}}},
        }
    },
    responses={201: {"description": "a new rule set"}, 413: {"description": "too large"}},
)
async def put_ruleset(
    name: Name, request: Request, response: Response, service: ServiceDep, _: Writer
) -> RulesetOut:
    """Replace (or create) a rule set. It is checked first: errors → 422 with the
    ``file:line:col`` diagnostics, and the previous version stays active."""
    body = bytearray()
    async for chunk in request.stream():
        body += chunk
        if len(body) > MAX_RULES_BYTES:
            raise Problem(413, "Content Too Large", "a rule set is at most 1 MB")
    try:
        text = body.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise Problem(422, "Invalid rule set", f"body: not UTF-8 text ({exc})") from None
    ruleset, diags = service.rules.compile(name, text)
    if ruleset is None:
        errors = [_diag(d) for d in diags if d.severity == "error"]
        raise Problem(
            422,
            "Rule set has errors",
            "; ".join(e.text.splitlines()[0] for e in errors[:5]),
            errors=[e.model_dump() for e in errors],
            diagnostics=[e.text for e in errors],
        )
    if not ruleset.affordances and name == service.rules.default:
        raise Problem(
            422, "Invalid rule set", f"{name}.aff: the default rule set needs affordances"
        )
    # in the thread pool: the writer lock may wait for another process (--workers N)
    row, created = await run_in_threadpool(_store, service, name, text)
    version = row.version
    compiled = Compiled(name, version, ruleset, tuple(diags), text)
    service.rules.remember(compiled)
    response.status_code = 201 if created else 200
    warnings = [d for d in diags if d.severity != "error"]
    return _out(row, compiled, service.rules.default, warnings)
