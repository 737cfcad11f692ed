"""Every route once, on SQLite and PostgreSQL; errors are problem details."""

from __future__ import annotations

import io
import os
import signal
import time

import afford
import numpy as np
import pytest
from afford.geometry.synthetic import make_scene, save_scene
from api_helpers import AUTH, zip_folder

PROBLEM = "application/problem+json"


@pytest.fixture(scope="module")
def scene_zip(tmp_path_factory: pytest.TempPathFactory) -> bytes:
    """A small generated RGB-D scene (one 320 x 240 view) zipped with its manifest."""
    folder = tmp_path_factory.mktemp("scene")
    save_scene(make_scene("obstacle", n_views=1, width=320, height=240), folder)
    return zip_folder(folder, prefix="obstacle/")


def wait_job(client, job_id: int, timeout: float = 120.0) -> dict:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = client.get(f"/v1/jobs/{job_id}", headers=AUTH).json()
        if job["state"] in ("done", "failed"):
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} did not finish: {job}")


def test_health_and_docs(client) -> None:
    r = client.get("/v1/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok"
    assert body["version"] == afford.__version__
    assert body["schema_revision"] == "0002"
    docs = client.get("/docs")
    assert docs.status_code == 200
    assert "/docs/assets/swagger-ui-bundle.js" in docs.text
    assert "cdn" not in docs.text.lower()  # local assets only
    assert client.get("/docs/assets/swagger-ui-bundle.js").status_code == 200
    schema = client.get("/openapi.json").json()
    assert "/v1/scenes/{scene_id}/hypotheses" in schema["paths"]
    assert "Problem" in schema["components"]["schemas"]


def test_upload_extract_and_read(make_client, scene_zip: bytes) -> None:
    client = make_client(run_jobs=True)
    r = client.post(
        "/v1/scenes",
        headers=AUTH,
        files={"file": ("obstacle.zip", scene_zip, "application/zip")},
        data={"seed": "0"},
    )
    assert r.status_code == 202, r.text
    created = r.json()
    assert set(created) == {"id", "job"}
    assert r.headers["location"] == f"/v1/scenes/{created['id']}"
    job = wait_job(client, created["job"])
    assert job["state"] == "done", job
    assert job["percent"] == 100.0
    assert job["error"] is None

    scene = client.get(f"/v1/scenes/{created['id']}", headers=AUTH).json()
    assert scene["state"] == "ready"
    assert scene["kind"] == "folder"
    assert scene["ruleset"] == "whole_body"
    assert scene["up_source"] == "manifest"
    assert scene["n_primitives"] >= 3
    assert "/tmp" not in str(scene["input"])  # no server path leaks out

    prims = client.get(f"/v1/scenes/{created['id']}/primitives", headers=AUTH).json()
    assert len(prims["items"]) == scene["n_primitives"]
    assert {p["type"] for p in prims["items"]} <= {"plane", "cylinder", "sphere"}

    hyps = client.get(f"/v1/scenes/{created['id']}/hypotheses", headers=AUTH).json()
    assert len(hyps["items"]) == scene["n_hypotheses"] > 0
    first = hyps["items"][0]
    assert {"id", "affordance", "primitive", "confidence", "state"} <= set(first)
    assert first["state"] == "hypothesis"
    assert not first["rule"].startswith("/")

    detail = client.get(f"/v1/hypotheses/{first['id']}", headers=AUTH).json()
    assert detail["evidence"] == []
    assert detail["explanation"] and "margin" in detail["explanation"][0]

    pts = client.get(f"/v1/scenes/{created['id']}/points?max_points=1000", headers=AUTH)
    assert pts.status_code == 200
    arr = np.load(io.BytesIO(pts.content))
    assert arr.shape == (1000, 4)
    assert set(np.unique(arr[:, 3]).astype(int)) <= {-1, *range(scene["n_primitives"])}

    listed = client.get("/v1/scenes", headers=AUTH).json()
    assert [s["id"] for s in listed["items"]] == [created["id"]]

    assert client.delete(f"/v1/scenes/{created['id']}", headers=AUTH).status_code == 204
    assert client.get(f"/v1/scenes/{created['id']}", headers=AUTH).status_code == 404
    assert client.get(f"/v1/hypotheses/{first['id']}", headers=AUTH).status_code == 404


def test_failed_extraction_names_the_problem(make_client) -> None:
    client = make_client(run_jobs=True)
    few = np.zeros((5, 3), dtype=np.float32)  # a valid .npy, far too few points
    buf = io.BytesIO()
    np.save(buf, few)
    r = client.post("/v1/scenes", headers=AUTH, files={"file": ("few.npy", buf.getvalue())})
    assert r.status_code == 202
    job = wait_job(client, r.json()["job"])
    assert job["state"] == "failed"
    assert job["error"] and "Traceback" not in job["error"]
    assert "/tmp" not in job["error"]
    scene = client.get(f"/v1/scenes/{r.json()['id']}", headers=AUTH).json()
    assert scene["state"] == "failed"


def test_a_killed_extraction_process_fails_its_job_only(make_client, scene_zip: bytes) -> None:
    """Extraction runs in a child process: SIGKILL it mid-job and that job is failed, saying
    so; the service answers meanwhile and the next job runs in a new process."""
    client = make_client(run_jobs=True)
    worker = client.app.state.service.runner.worker
    files = {"file": ("obstacle.zip", scene_zip, "application/zip")}
    first = client.post("/v1/scenes", headers=AUTH, files=files).json()
    deadline = time.monotonic() + 60
    while worker.pid is None and time.monotonic() < deadline:
        time.sleep(0.01)
    pid = worker.pid
    assert pid is not None and pid != os.getpid()
    os.kill(pid, signal.SIGKILL)
    job = wait_job(client, first["job"])
    assert job["state"] == "failed"
    assert job["error"].startswith("the extraction process ended (signal 9)"), job["error"]
    assert client.get("/v1/health").status_code == 200
    assert client.get(f"/v1/scenes/{first['id']}", headers=AUTH).json()["state"] == "failed"

    second = client.post("/v1/scenes", headers=AUTH, files=files).json()
    assert wait_job(client, second["job"])["state"] == "done"
    assert worker.pid not in (None, pid)


def test_queued_job_state(client) -> None:
    """Without the worker, a new job stays queued with no stage."""
    buf = io.BytesIO()
    np.save(buf, np.random.default_rng(0).random((2000, 3)).astype(np.float32))
    r = client.post("/v1/scenes", headers=AUTH, files={"file": ("c.npy", buf.getvalue())})
    job = client.get(f"/v1/jobs/{r.json()['job']}", headers=AUTH).json()
    assert job["state"] == "queued"
    assert job["percent"] == 0.0
    pts = client.get(f"/v1/scenes/{r.json()['id']}/points", headers=AUTH)
    assert pts.status_code == 409
    assert pts.headers["content-type"] == PROBLEM


@pytest.mark.parametrize(
    ("method", "path", "status"),
    [
        ("get", "/v1/scenes/999", 404),
        ("get", "/v1/jobs/999", 404),
        ("get", "/v1/hypotheses/999", 404),
        ("get", "/v1/scenes/999/hypotheses", 404),
        ("get", "/v1/scenes/999/primitives", 404),
        ("get", "/v1/rulesets/nope", 404),
        ("get", "/v1/nothing-here", 404),
        ("delete", "/v1/health", 405),
        ("get", "/v1/scenes/abc", 422),
        ("get", "/v1/scenes/0", 422),
        ("get", "/v1/scenes/99999999999", 422),
    ],
)
def test_errors_are_problem_details(client, method: str, path: str, status: int) -> None:
    r = getattr(client, method)(path, headers=AUTH)
    assert r.status_code == status
    assert r.headers["content-type"] == PROBLEM
    body = r.json()
    assert body["status"] == status
    assert body["title"] and body["detail"]
    assert body["instance"] == path
    assert "Traceback" not in r.text


def test_validation_error_names_the_field(client, seeded: int) -> None:
    r = client.get(f"/v1/scenes/{seeded}/hypotheses?min_confidence=2", headers=AUTH)
    assert r.status_code == 422
    assert r.headers["content-type"] == PROBLEM
    body = r.json()
    assert body["errors"][0]["field"] == "query.min_confidence"
    assert "query.min_confidence" in body["detail"]
