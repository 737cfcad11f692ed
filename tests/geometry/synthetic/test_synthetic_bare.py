"""Bare fused clouds: a generated scene handed over as a SLAM system writes it."""

import numpy as np
import pytest
from afford.geometry.io import load_scene
from afford.geometry.synthetic import SyntheticSceneError, make_scene, save_scene


@pytest.fixture(scope="module")
def pair():
    kw = {"n_views": 2, "width": 160, "height": 120, "seed": 3}
    return make_scene("obstacle", **kw), make_scene("obstacle", bare=True, **kw)


def test_bare_cloud_is_the_valid_points_without_sensor_information(pair):
    rays, bare = pair
    assert not bare.scene.camera_origins_known
    assert bare.scene.point_origins() is None
    assert "view" not in bare.scene.fields
    assert bare.scene.valid.all()
    valid = rays.scene.valid
    assert np.array_equal(bare.scene.points, rays.scene.points[valid])
    assert np.array_equal(bare.labels, rays.labels[valid])
    assert [p.n_points for p in bare.primitives] == [p.n_points for p in rays.primitives]


def test_voxel_fusion_averages_points_and_keeps_the_majority_label():
    kw = {"n_views": 2, "width": 160, "height": 120, "seed": 3, "bare": True}
    full = make_scene("obstacle", **kw)
    fused = make_scene("obstacle", fuse_voxel_m=0.02, **kw)
    assert fused.scene.n_points < full.scene.n_points
    assert fused.labels.shape == (fused.scene.n_points,)
    # each fused point lies on the part it is labelled with, within the noise and half a voxel
    floor = fused.parts.index("floor")
    z = fused.scene.points[fused.labels == floor, 2]
    assert np.abs(np.median(z)) < 0.01
    counts = np.bincount(fused.labels[fused.labels >= 0], minlength=len(fused.parts))
    assert [p.n_points for p in fused.primitives] == counts.tolist()


def test_fuse_voxel_needs_bare():
    with pytest.raises(SyntheticSceneError, match="bare"):
        make_scene("obstacle", n_views=1, width=32, height=24, fuse_voxel_m=0.01)


def test_bare_scene_saves_as_an_xyz_ply_and_loads_without_sensor_positions(pair, tmp_path):
    _, bare = pair
    folder = save_scene(bare, tmp_path / "bare")
    assert sorted(p.name for p in folder.iterdir()) == [
        "cloud.ply", "ground_truth.json", "labels.npy", "scene.yaml",
    ]  # fmt: skip
    head = (folder / "cloud.ply").read_bytes()[:300].decode("ascii", "replace")
    assert "property float x\nproperty float y\nproperty float z\nend_header" in head
    scene = load_scene(folder)
    assert not scene.camera_origins_known
    assert scene.n_points == bare.scene.n_points
    assert np.allclose(scene.points, bare.scene.points, atol=1e-6)
    assert np.array_equal(np.load(folder / "labels.npy"), bare.labels)
