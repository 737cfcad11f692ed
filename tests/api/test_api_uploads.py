"""Uploads: size limit (413), type (415) and content (422) checked before anything is stored."""

from __future__ import annotations

import numpy as np
import pytest
from api_helpers import AUTH, npy_bytes, zip_members

PROBLEM = "application/problem+json"
CLOUD = npy_bytes(np.random.default_rng(0).random((500, 3)))


def leftovers(client) -> list[str]:
    """Files left under DATA/tmp and DATA/scenes."""
    service = client.app.state.service
    return [p.name for d in (service.tmp_dir, service.scenes_dir) for p in d.iterdir()]


def post(client, name: str, data: bytes, **form: str):
    return client.post("/v1/scenes", headers=AUTH, files={"file": (name, data)}, data=form)


def test_413_beyond_the_limit(make_client) -> None:
    client = make_client(max_upload_bytes=4096)
    r = post(client, "big.npy", npy_bytes(np.zeros((2000, 3))))
    assert r.status_code == 413
    assert r.headers["content-type"] == PROBLEM
    assert "limit" in r.json()["detail"]
    assert leftovers(client) == []
    assert post(client, "small.npy", npy_bytes(np.zeros((10, 3)))).status_code == 202


def test_413_while_streaming_without_content_length(make_client) -> None:
    """A chunked body has no Content-Length: the limit is enforced as bytes arrive."""
    client = make_client(max_upload_bytes=4096)
    boundary = "xyz"
    head = (
        f'--{boundary}\r\nContent-Disposition: form-data; name="file"; filename="a.npy"\r\n\r\n'
    ).encode()

    def body():
        yield head
        for _ in range(10):
            yield b"\0" * 1024
        yield f"\r\n--{boundary}--\r\n".encode()

    r = client.post(
        "/v1/scenes",
        headers={**AUTH, "Content-Type": f"multipart/form-data; boundary={boundary}"},
        content=body(),
    )
    assert r.status_code == 413
    assert leftovers(client) == []


@pytest.mark.parametrize(
    ("name", "data", "status", "words"),
    [
        ("mesh.obj", b"v 0 0 0\n", 415, ".obj is not a scene file"),
        ("noext", b"1 2 3\n", 415, "no extension"),
        ("cloud.ply", b"not a ply\n", 422, "PLY header"),
        ("cloud.npy", b"\x93NUMPY garbage", 422, "not an .npy"),
        ("cloud.npy", npy_bytes(np.zeros((4, 4, 3))), 422, "N x 3"),
        ("cloud.xyz", b"hello world\n", 422, "x y z"),
        ("cloud.pcd", b"garbage\n", 422, "PCD header"),
        ("cloud.ply", b"", 422, "empty"),
        ("scene.zip", b"PK not really", 422, "not a readable zip"),
        ("scene.zip", zip_members({"a/cloud.npy": CLOUD}), 422, "no scene.yaml"),
        ("scene.zip", zip_members({"../evil": b"x", "scene.yaml": b""}), 422, "unsafe path"),
        ("scene.zip", zip_members({"/etc/evil": b"x", "scene.yaml": b""}), 422, "unsafe path"),
        ("scene.zip", zip_members({"a/../../x": b"x", "scene.yaml": b""}), 422, "unsafe path"),
    ],
)
def test_bad_type_or_content(client, name: str, data: bytes, status: int, words: str) -> None:
    r = post(client, name, data)
    assert r.status_code == status, r.text
    assert r.headers["content-type"] == PROBLEM
    assert words in r.json()["detail"]
    assert leftovers(client) == []
    with client.app.state.service.db.read() as s:
        from afford.api.storage import repo

        assert repo.scene_keys(s) == set()


def test_zip_with_a_symlink_is_refused(client) -> None:
    import io
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w") as zf:
        zf.writestr("scene.yaml", "")
        link = zipfile.ZipInfo("cloud.npy")
        link.external_attr = 0o120777 << 16
        zf.writestr(link, "/etc/passwd")
    r = post(client, "s.zip", buf.getvalue())
    assert r.status_code == 422
    assert "is a link" in r.json()["detail"]


def test_zip_bomb_is_refused(make_client) -> None:
    client = make_client(max_unzipped_bytes=10_000)
    import io
    import zipfile

    buf = io.BytesIO()
    with zipfile.ZipFile(buf, "w", zipfile.ZIP_DEFLATED) as zf:
        zf.writestr("scene.yaml", "")
        zf.writestr("cloud.npy", b"\0" * 1_000_000)
    assert len(buf.getvalue()) < 10_000
    r = post(client, "s.zip", buf.getvalue())
    assert r.status_code == 422
    assert "once extracted" in r.json()["detail"]


def test_zip_scene_is_placed_under_data(client) -> None:
    r = post(client, "s.zip", zip_members({"room/scene.yaml": b"x", "room/cloud.npy": CLOUD}))
    assert r.status_code == 202
    service = client.app.state.service
    (folder,) = list(service.scenes_dir.iterdir())
    assert (folder / "input" / "room" / "scene.yaml").is_file()
    with service.db.read() as s:
        from afford.api.storage.models import Scene

        scene = s.get(Scene, r.json()["id"])
        assert scene.input_path == "input/room"
        assert scene.name == "s.zip"


@pytest.mark.parametrize(
    ("form", "field"),
    [
        ({"up": "0,0"}, "form.up"),
        ({"up": "0,0,0"}, "form.up"),
        ({"scale": "-1"}, "form.scale"),
        ({"scale": "nan"}, "form.scale"),
        ({"seed": "x"}, "form.seed"),
        ({"seed": "-3"}, "form.seed"),
        ({"path": "pixels"}, "form.path"),
        ({"path": "Grid"}, "form.path"),
        ({"clutter": "maybe"}, "form.clutter"),
        ({"path": "points", "clutter": "false"}, "form.clutter"),
        ({"ruleset": "../etc"}, "form.ruleset"),
        ({"ruleset": "unknown"}, "form.ruleset"),
    ],
)
def test_bad_form_fields(client, form: dict, field: str) -> None:
    r = post(client, "c.npy", CLOUD, **form)
    assert r.status_code == 422
    assert r.json()["errors"][0]["field"] == field
    assert leftovers(client) == []


def test_client_file_name_never_reaches_the_file_system(client) -> None:
    r = post(client, "../../../../tmp/evil.npy", CLOUD)
    assert r.status_code == 202
    service = client.app.state.service
    (folder,) = list(service.scenes_dir.iterdir())
    assert sorted(p.name for p in folder.iterdir()) == ["input.npy"]
    scene = client.get(f"/v1/scenes/{r.json()['id']}", headers=AUTH).json()
    assert scene["name"] == "evil.npy"


def test_not_multipart(client) -> None:
    r = client.post("/v1/scenes", headers=AUTH, content=b"x", params={})
    assert r.status_code == 415
    r = client.post("/v1/scenes", headers=AUTH, data={"up": "0,0,1"})
    assert r.status_code in (415, 422)


def test_missing_file_part(client) -> None:
    r = client.post(
        "/v1/scenes", headers=AUTH, files={"other": ("x.npy", CLOUD)}, data={"up": "auto"}
    )
    assert r.status_code == 422
    assert "'file' part is missing" in r.json()["detail"]
