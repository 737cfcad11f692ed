"""Scenes: upload (an extraction job), read, list primitives and points, delete."""

from __future__ import annotations

import io
import math
import shutil
import uuid
from typing import Annotated, Any

import numpy as np
from fastapi import APIRouter, Query, Request, Response
from starlette.concurrency import run_in_threadpool

from .. import uploads
from ..auth import Reader, Writer
from ..deps import Id, PageDep, ServiceDep
from ..problems import PROBLEM_RESPONSES, Problem, field_error, not_found
from ..rules import NAME_RE
from ..schemas import PrimitivePage, SceneCreated, SceneOut, ScenePage, SceneState
from ..storage import repo

router = APIRouter(prefix="/scenes", tags=["scenes"], responses=PROBLEM_RESPONSES)

PATHS = ("auto", "grid", "points")
"""Values of the ``path`` form field (``ExtractParams.path``)."""

_UPLOAD_BODY: dict[str, Any] = {
    "requestBody": {
        "required": True,
        "content": {
            "multipart/form-data": {
                "schema": {
                    "type": "object",
                    "required": ["file"],
                    "properties": {
                        "file": {
                            "type": "string",
                            "format": "binary",
                            "description": "a cloud (.ply .pcd .xyz .txt .npy) or a .zip of a "
                            "folder with scene.yaml",
                        },
                        "up": {"type": "string", "description": "'auto' or x,y,z"},
                        "scale": {"type": "number", "description": "file units to metres"},
                        "seed": {"type": "integer", "description": "RANSAC seed (0)"},
                        "path": {
                            "type": "string",
                            "enum": list(PATHS),
                            "description": "decomposition, as afford extract --path: 'auto' "
                            "(default) the grid path for one organised frame (organised PCD, "
                            "one RGB-D frame) and the points path otherwise; 'grid' (one "
                            "organised frame only); 'points' the voxel/RANSAC path",
                        },
                        "clutter": {
                            "type": "boolean",
                            "description": "grid path: also fit the pixels the grid leaves "
                            "(small objects); default true, false as afford extract "
                            "--no-clutter; not with path points",
                        },
                        "ruleset": {"type": "string", "description": "rule set (default one)"},
                    },
                }
            }
        },
    }
}


def _fail(field: str, message: str) -> Problem:
    return field_error(f"form.{field}", message)


_BOOLEANS = {"true": True, "1": True, "yes": True, "false": False, "0": False, "no": False}


def _path_options(fields: dict[str, str]) -> dict[str, Any]:
    """The form fields path and clutter as stored options; absent ones take ExtractParams'
    defaults (path auto, clutter on the grid path), as ``afford extract`` without flags."""
    opts: dict[str, Any] = {}
    path = fields.get("path", "").strip()
    if path:
        if path not in PATHS:
            raise _fail("path", f"expected one of {', '.join(PATHS)}, got {path!r}")
        opts["path"] = path
    clutter = fields.get("clutter", "").strip()
    if clutter:
        if clutter.lower() not in _BOOLEANS:
            raise _fail("clutter", f"expected true or false, got {clutter!r}")
        if path == "points":
            raise _fail(
                "clutter",
                "applies to the grid path (path grid or auto); path points fits every point",
            )
        opts["clutter"] = _BOOLEANS[clutter.lower()]
    return opts


def _options(fields: dict[str, str], service: Any) -> tuple[dict[str, Any], str]:
    """Check the form fields up, scale, seed, path, clutter, ruleset before anything is
    stored."""
    from afford.extract import _parse_up

    opts: dict[str, Any] = {}
    if fields.get("up", "").strip():
        try:
            parsed = _parse_up(fields["up"])
        except ValueError as exc:
            raise _fail("up", str(exc).removeprefix("up: ")) from None
        opts["up"] = parsed if isinstance(parsed, str) else list(parsed)  # type: ignore[arg-type]
    if fields.get("scale", "").strip():
        try:
            scale = float(fields["scale"])
        except ValueError:
            raise _fail("scale", f"expected a positive number, got {fields['scale']!r}") from None
        if not (math.isfinite(scale) and scale > 0):
            raise _fail("scale", f"expected a positive number, got {fields['scale']!r}")
        opts["scale"] = scale
    seed = fields.get("seed", "").strip() or "0"
    try:
        opts["seed"] = int(seed)
    except ValueError:
        raise _fail("seed", f"expected an integer, got {seed!r}") from None
    if not 0 <= opts["seed"] < 2**32:
        raise _fail("seed", f"expected 0 <= seed < 2^32, got {seed}")
    opts.update(_path_options(fields))
    name = fields.get("ruleset", "").strip() or service.rules.default
    if not NAME_RE.match(name):
        raise _fail("ruleset", f"not a rule set name: {name!r}")
    return opts, name


def _register(
    service: Any, up: uploads.Upload, opts: dict[str, Any], ruleset: str
) -> tuple[int, int]:
    if service.rules.get(service.db, ruleset) is None:
        uploads.discard(up)
        raise _fail("ruleset", f"no rule set {ruleset!r} (GET /v1/rulesets)")
    key = uuid.uuid4().hex
    folder = service.scenes_dir / key
    kind, rel = uploads.check_and_place(
        up, folder, max_unzipped=service.settings.max_unzipped_bytes
    )
    try:
        with service.db.write() as s:
            ids = repo.create_scene(
                s,
                key=key,
                name=up.filename,
                kind=kind,
                input_path=rel,
                options=opts,
                ruleset=ruleset,
            )
    except BaseException:
        shutil.rmtree(folder, ignore_errors=True)
        raise
    return ids


@router.post(
    "",
    status_code=202,
    response_model=SceneCreated,
    openapi_extra=_UPLOAD_BODY,
    responses={
        413: {"description": "the upload is larger than the limit"},
        415: {"description": "not a scene file type"},
    },
)
async def post_scene(
    request: Request, response: Response, service: ServiceDep, _: Writer
) -> SceneCreated:
    """Upload a scene (multipart: ``file``; optional ``up``, ``scale``, ``seed``, ``path``,
    ``clutter``, ``ruleset``).

    The upload is checked (type, content, zip members) and registered; extraction runs as a
    background job: poll ``GET /v1/jobs/{job}``.
    """
    up = await uploads.receive(request, service.tmp_dir, service.settings.max_upload_bytes)
    try:
        opts, ruleset = _options(up.fields, service)
    except Problem:
        uploads.discard(up)
        raise
    scene_id, job_id = await run_in_threadpool(_register, service, up, opts, ruleset)
    if service.runner is not None:
        service.runner.notify()
    response.headers["Location"] = f"/v1/scenes/{scene_id}"
    return SceneCreated(id=scene_id, job=job_id)


@router.get("", response_model=ScenePage)
def list_scenes(
    page: PageDep,
    service: ServiceDep,
    _: Reader,
    state: Annotated[SceneState | None, Query(description="only scenes in this state")] = None,
) -> ScenePage:
    """Scenes, oldest first."""
    with service.db.read() as s:
        items, nxt = repo.list_scenes(s, after=page.after, limit=page.limit, state=state)
    return ScenePage(items=[SceneOut.model_validate(i) for i in items], next=nxt)


@router.get("/{scene_id}", response_model=SceneOut)
def get_scene(scene_id: Id, service: ServiceDep, _: Reader) -> SceneOut:
    """A scene: its state, extraction summary (input, up, timings) and counts."""
    with service.db.read() as s:
        scene = repo.get_scene(s, scene_id)
    if scene is None:
        raise not_found("scene", scene_id)
    return SceneOut.model_validate(scene)


@router.delete("/{scene_id}", status_code=204)
def delete_scene(scene_id: Id, service: ServiceDep, _: Writer) -> Response:
    """Delete a scene, its primitives, hypotheses, evidence and files."""
    with service.db.write() as s:
        key = repo.delete_scene(s, scene_id)
    if key is None:
        raise not_found("scene", scene_id)
    shutil.rmtree(service.scenes_dir / key, ignore_errors=True)
    return Response(status_code=204)


@router.get("/{scene_id}/primitives", response_model=PrimitivePage)
def list_primitives(scene_id: Id, page: PageDep, service: ServiceDep, _: Reader) -> PrimitivePage:
    """The scene's primitives as in afford.extract/1, by id."""
    with service.db.read() as s:
        if repo.scene_key(s, scene_id) is None:
            raise not_found("scene", scene_id)
        items, nxt = repo.list_primitives(s, scene_id, after=page.after, limit=page.limit)
    return PrimitivePage.model_validate({"items": items, "next": nxt})


@router.get(
    "/{scene_id}/points",
    response_class=Response,
    responses={200: {"content": {"application/x-npy": {}}, "description": "(M, 4) float32"}},
)
def get_points(
    scene_id: Id,
    service: ServiceDep,
    _: Reader,
    max_points: Annotated[int, Query(ge=1, le=5_000_000)] = 200_000,
) -> Response:
    """Valid points with their primitive label, subsampled evenly to at most ``max_points``.

    An ``.npy`` (M, 4) float32 array: x, y, z (m, world frame) and the primitive id (-1 none).
    """
    with service.db.read() as s:
        key = repo.scene_key(s, scene_id)
        scene = repo.get_scene(s, scene_id) if key else None
    if key is None or scene is None:
        raise not_found("scene", scene_id)
    if scene["state"] != "ready":
        raise Problem(409, "Scene not ready", f"scene {scene_id} is {scene['state']}")
    folder = service.scenes_dir / key
    points = np.load(folder / "points.npy", mmap_mode="r")
    labels = np.load(folder / "labels.npy", mmap_mode="r")
    valid = np.flatnonzero(np.isfinite(points).all(axis=1))
    if len(valid) > max_points:
        valid = valid[np.linspace(0, len(valid) - 1, max_points).astype(np.int64)]
    out = np.zeros((len(valid), 4), dtype=np.float32)
    out[:, :3] = points[valid]
    out[:, 3] = labels[valid]
    buf = io.BytesIO()
    np.save(buf, out)
    return Response(buf.getvalue(), media_type="application/x-npy")
