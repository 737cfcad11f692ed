"""The extraction's path through the service: by default what ``afford extract`` runs without
flags (``ExtractParams()``: the grid path with its clutter stages on one organised frame); the
``path`` and ``clutter`` form fields choose another, as ``--path`` and ``--no-clutter`` do."""

from __future__ import annotations

import pytest
from afford.geometry.decompose.params import PATHS
from api_helpers import AUTH, zip_folder
from test_api_routes import wait_job


@pytest.fixture(scope="module")
def frame_zip(depth_frame) -> bytes:
    """The generated depth frame (`depth_frame`) zipped with its manifest: one organised frame,
    what is loaded is the depth image."""
    return zip_folder(depth_frame, prefix="frame/")


def _ran(client, frame_zip: bytes, **form: str) -> tuple[dict, dict]:
    """Upload the frame with ``form``, wait for its job: (the scene, its extract_params)."""
    r = client.post("/v1/scenes", headers=AUTH, files={"file": ("frame.zip", frame_zip)}, data=form)
    assert r.status_code == 202, r.text
    job = wait_job(client, r.json()["job"])
    assert job["state"] == "done", job
    scene = client.get(f"/v1/scenes/{r.json()['id']}", headers=AUTH).json()
    return scene, scene["input"]["extract_params"]


def test_default_path_is_the_commands_and_the_form_chooses(make_client, frame_zip) -> None:
    client = make_client(run_jobs=True)
    scene, default = _ran(client, frame_zip)
    assert (default["path"], default["grid_clutter"]) == ("grid", True)
    assert "path" not in scene["options"]  # the default is not frozen into the stored options
    scene, points = _ran(client, frame_zip, path="points")
    assert (points["path"], points["grid_clutter"]) == ("points", False)
    assert scene["options"]["path"] == "points"
    scene, bare = _ran(client, frame_zip, path="grid", clutter="false")
    assert (bare["path"], bare["grid_clutter"]) == ("grid", False)
    assert scene["options"]["clutter"] is False
    # apart from path and clutter, the parameters are the library's defaults in all three
    for doc in (points, bare):
        rest = {k: v for k, v in doc.items() if k not in ("path", "grid_clutter")}
        assert rest == {k: v for k, v in default.items() if k not in ("path", "grid_clutter")}


def test_openapi_documents_path_and_clutter(client) -> None:
    body = client.get("/openapi.json").json()["paths"]["/v1/scenes"]["post"]["requestBody"]
    props = body["content"]["multipart/form-data"]["schema"]["properties"]
    assert props["path"]["enum"] == list(PATHS)
    assert props["clutter"]["type"] == "boolean"
    assert {"file", "up", "scale", "seed", "ruleset"} <= set(props)  # none removed
