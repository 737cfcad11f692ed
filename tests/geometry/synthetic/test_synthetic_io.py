"""save_scene writes files that re-read consistently."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from afford.geometry.synthetic import SyntheticSceneError, load_ground_truth, make_scene, save_scene
from PIL import Image


@pytest.fixture(scope="module")
def saved(tmp_path_factory):
    synth = make_scene("kitchen", n_views=2, width=160, height=120, seed=5)
    folder = save_scene(synth, tmp_path_factory.mktemp("kitchen") / "out")
    return synth, folder


def test_cloud_and_labels_reread(saved):
    synth, folder = saved
    cloud = np.load(folder / "cloud.npy")
    labels = np.load(folder / "labels.npy")
    assert cloud.dtype == np.float32 and cloud.shape == (synth.scene.n_points, 3)
    assert np.array_equal(np.isnan(cloud).any(1), ~synth.scene.valid)
    assert np.allclose(cloud[synth.scene.valid], synth.scene.points[synth.scene.valid], atol=1e-6)
    assert labels.dtype == np.int32 and np.array_equal(labels, synth.labels)


def test_ground_truth_rereads(saved):
    synth, folder = saved
    doc = json.loads((folder / "ground_truth.json").read_text())
    assert doc["scene"] == "kitchen" and doc["n_points"] == synth.scene.n_points
    assert [p["name"] for p in doc["parts"]] == list(synth.parts)
    names, prims = load_ground_truth(folder)
    assert names == synth.parts
    assert prims == synth.primitives


def test_frames_reread(saved):
    synth, folder = saved
    k = np.loadtxt(folder / "camera-intrinsics.txt")
    assert np.allclose(k, synth.intrinsics)
    for i, frame in enumerate(synth.frames):
        png = np.asarray(Image.open(folder / f"frame-{i:06d}.depth.png"))
        assert png.dtype == np.uint16 and png.shape == frame.depth_m.shape
        ok = np.isfinite(frame.depth_m)
        assert np.array_equal(png > 0, ok)
        assert np.abs(png[ok] / 1000.0 - frame.depth_m[ok]).max() <= 0.0005 + 1e-6
        pose = np.loadtxt(folder / f"frame-{i:06d}.pose.txt")
        assert np.allclose(pose, frame.T_world_camera)


def test_manifest(saved):
    synth, folder = saved
    man = yaml.safe_load((folder / "scene.yaml").read_text())
    assert man["up_direction"]["status"] == "known"
    assert man["up_direction"]["vector"] == [0.0, 0.0, 1.0]
    assert man["coordinate_frame"]["name"] == "world_z_up"
    roles = {}
    for f in man["files"]:
        roles.setdefault(f["role"], []).append(f["path"])
        assert (folder / f["path"]).is_file(), f["path"]
    assert roles["cloud"] == ["cloud.npy"] and roles["intrinsics"] == ["camera-intrinsics.txt"]
    assert roles["depth"] == ["frame-000000.depth.png", "frame-000001.depth.png"]
    assert roles["pose"] == ["frame-000000.pose.txt", "frame-000001.pose.txt"]
    assert man["intrinsics"]["fx"] == pytest.approx(synth.intrinsics[0, 0])
    assert man["real_data"] is False
    assert np.allclose(man["sensor"]["camera_origins_world"], synth.scene.camera_origins)


def test_load_ground_truth_errors(tmp_path):
    with pytest.raises(SyntheticSceneError, match="cannot read"):
        load_ground_truth(tmp_path)
    bad = tmp_path / "ground_truth.json"
    bad.write_text("{\n  oops")
    with pytest.raises(SyntheticSceneError, match=r"ground_truth.json:2: not JSON"):
        load_ground_truth(bad)
    bad.write_text(json.dumps({"schema": "other/1"}))
    with pytest.raises(SyntheticSceneError, match="'schema'"):
        load_ground_truth(bad)
    bad.write_text(
        json.dumps({"schema": "afford.synthetic/1", "parts": [{"name": "x", "type": "plane"}]})
    )
    with pytest.raises(SyntheticSceneError, match=r"parts\[0\]"):
        load_ground_truth(bad)
