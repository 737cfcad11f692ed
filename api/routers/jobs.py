"""``GET /v1/jobs/{id}``: the state of an extraction job."""

from __future__ import annotations

from fastapi import APIRouter

from ..auth import Reader
from ..deps import Id, ServiceDep
from ..problems import PROBLEM_RESPONSES, not_found
from ..schemas import JobOut
from ..storage import repo

router = APIRouter(prefix="/jobs", tags=["jobs"], responses=PROBLEM_RESPONSES)


@router.get("/{job_id}", response_model=JobOut)
def get_job(job_id: Id, service: ServiceDep, _: Reader) -> JobOut:
    """State (queued, running, done, failed), stage and percent of the stage, error."""
    with service.db.read() as s:
        job = repo.get_job(s, job_id)
    if job is None:
        raise not_found("job", job_id)
    return JobOut.model_validate(job)
