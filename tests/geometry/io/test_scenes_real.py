"""Every format in ../shared/scenes loads with the counts its manifest records (read by path)."""

from __future__ import annotations

import json

import numpy as np
import pytest
import yaml
from afford.geometry.io import (
    Intrinsics,
    backproject,
    load_scene,
    read_cloud,
    read_depth,
    read_pcd,
)

pytestmark = pytest.mark.scenes

CLOUD_SCENES = [
    "bobkov_room1", "geotransformer_3dmatch_pair", "mosd_learn0", "mosd_learn33", "mosd_test24",
    "mosd_test55", "pcl_grabber_sequence", "pcl_milk_cartoon_clorox", "pcl_office1",
    "pcl_region_growing_rgb", "pcl_room_scans", "pcl_table_scene_mug", "sewer_pipe_180mm",
    "sewer_pipe_340mm_1453",
]  # fmt: skip


def _manifest(folder):
    return yaml.safe_load((folder / "scene.yaml").read_text())


@pytest.mark.parametrize("scene_id", CLOUD_SCENES)
def test_cloud_files_match_manifest_stats(scene_path, scene_id):
    folder = scene_path(scene_id)
    for entry in [f for f in _manifest(folder)["files"] if f["role"] == "cloud"]:
        cloud = read_cloud(folder / entry["path"])
        stats = entry["stats"]
        assert cloud.n_points == stats["points"]
        n_valid = int(np.isfinite(cloud.points).all(axis=1).sum())
        assert n_valid == stats.get("valid_points", stats["points"])
        lo, hi = np.nanmin(cloud.points, axis=0), np.nanmax(cloud.points, axis=0)
        np.testing.assert_allclose(lo, stats["bbox_min_m"], atol=1e-3)
        np.testing.assert_allclose(hi, stats["bbox_max_m"], atol=1e-3)
        fmt = entry["format"]
        if fmt.get("type") == "PCD":
            assert cloud.meta["encoding"] == fmt["encoding"]
            assert cloud.meta["organized"] == fmt["organized"]
            assert (cloud.colors is not None) == ("color" in fmt)


@pytest.mark.parametrize("scene_id", ["mosd_learn0", "mosd_test55", "bobkov_room1"])
def test_label_field(scene_path, scene_id):
    folder = scene_path(scene_id)
    man = _manifest(folder)
    scene = load_scene(folder)
    labels = scene.fields["label"]
    assert labels.shape == (scene.n_points,) and labels.dtype == np.uint32
    summary = man["ground_truth"]["summary"]
    per_label = summary.get("points_per_label") or next(iter(summary.values()))["points_per_label"]
    values, counts = np.unique(labels, return_counts=True)
    assert {str(v): int(c) for v, c in zip(values, counts, strict=True)} == {
        str(k): int(v) for k, v in per_label.items()
    }
    if scene_id.startswith("mosd"):
        assert not scene.valid[labels == 0].any()  # label 0 = NaN point


def test_manifest_scene_up_and_colour(scene_path):
    s = load_scene(scene_path("pcl_office1"))
    assert s.up_source == "manifest" and s.source["frame"] == "camera_optical"
    np.testing.assert_allclose(s.up, np.array([-0.082, -0.997, 0.005]) / np.linalg.norm(
        [-0.082, -0.997, 0.005]))  # fmt: skip
    assert s.colors.shape == (307200, 3) and s.colors.dtype == np.uint8
    assert (s.n_points, s.n_valid) == (307200, 254456)
    given = load_scene(scene_path("pcl_office1") / "office1.pcd", up=[0, -1, 0])
    assert given.up_source == "given"
    # a file of a manifest folder takes the folder's frame and up
    file_only = load_scene(scene_path("pcl_office1") / "office1.pcd")
    assert file_only.up_source == "manifest" and file_only.source["frame"] == "camera_optical"
    json.dumps(s.source)  # the CLI writes it into the extract JSON


def test_grabber_tiff_backprojection_matches_pcd(scene_path):
    folder = scene_path("pcl_grabber_sequence")
    K = Intrinsics(fx=525.0, fy=525.0, cx=320.0, cy=240.0, width=640, height=480)
    stamps = ["20121214T142255.814212", "20121214T142256.068683", "20121214T142256.332395"]
    for stamp in stamps:
        depth = read_depth(folder / "tiff" / f"frame_{stamp}_depth.tiff", depth_scale_m=0.001)
        pts = backproject(depth, K)
        ref = read_pcd(folder / "pcd" / f"frame_{stamp}.pcd").points
        ok = np.isfinite(ref).all(axis=1)
        np.testing.assert_array_equal(np.isfinite(pts).all(axis=1), ok)  # same valid mask
        assert np.abs(pts[ok] - ref[ok]).max() < 1e-5


def test_sevenscenes_five_frames_fused_with_gt_poses(scene_path):
    folder = scene_path("sevenscenes_redkitchen")
    man = _manifest(folder)
    s = load_scene(folder, max_frames=5)
    depth_entries = [f for f in man["files"] if f["role"] == "depth"][:5]
    assert s.n_points == 5 * 640 * 480
    assert s.n_valid == sum(f["stats"]["valid_pixels"] for f in depth_entries)
    assert s.source["frames"] == 5 and s.source["depth_scale_m"] == 0.001
    assert s.source["invalid_values"] == [0, 65535]
    poses = np.stack([np.loadtxt(folder / f"frame-{i:06d}.pose.txt") for i in range(5)])
    np.testing.assert_allclose(s.camera_origins, poses[:, :3, 3])
    assert s.up_source == "manifest"
    np.testing.assert_allclose(s.up, [0.00887460355, -0.904425621, -0.426539183], atol=1e-6)
    z = np.linalg.norm(s.points[s.valid] - s.camera_origins[0], axis=1)
    assert 0.5 < np.median(z) < 4.0  # in metres, near the cameras


def test_cape_tunnel_depth_with_calibration(scene_path):
    folder = scene_path("cape_tunnel")
    s = load_scene(folder)
    assert (s.n_points, s.n_valid) == (307200, 261944)
    assert s.source["intrinsics"]["fx"] == pytest.approx(575.9269)
    assert s.up_source == "manifest" and s.source["frame"] == "camera_optical"
    z = s.points[s.valid][:, 2]
    assert z.min() == pytest.approx(0.832, abs=1e-3) and z.max() == pytest.approx(6.99, abs=1e-3)


def test_cape_folder_without_manifest_reads_calib_xml(scene_path, tmp_path):
    src = scene_path("cape_tunnel")
    # the manifest-less path: link the depth image and calib xml (no copy of the data)
    (tmp_path / "depth_0.png").symlink_to(src / "depth_0.png")
    (tmp_path / "calib_params.xml").symlink_to(src / "calib_params.xml")
    s = load_scene(tmp_path, up=[0, -1, 0])
    assert s.n_valid == 261944
    assert s.source["intrinsics"]["fx"] == pytest.approx(575.92685448804468)


@pytest.mark.parametrize("scene_id", ["bobkov_room1", "pcl_room_scans"])
def test_z_up_scenes(scene_path, scene_id):
    s = load_scene(scene_path(scene_id))
    assert s.up_source == "manifest" and np.allclose(s.up, [0, 0, 1])
    assert "z_up" in s.source["frame"]


def test_room_scans_concatenated(scene_path):
    s = load_scene(scene_path("pcl_room_scans"))
    assert s.n_points == 112586 + 112624
    assert any("concatenated" in n for n in s.source["notes"])
    assert load_scene(scene_path("pcl_room_scans"), max_frames=1).n_points == 112586


@pytest.mark.parametrize("scene_id", ["sewer_pipe_180mm", "sewer_pipe_340mm_1453"])
def test_sewer_pipes_in_metres_despite_outliers(scene_path, scene_id):
    folder = scene_path(scene_id)
    s = load_scene(folder)  # no UnitsError: z = -65.535 m outliers don't fool the check
    stats = _manifest(folder)["files"][0]["stats"]
    assert s.n_points == stats["points"]
    assert (
        int(np.isclose(s.points[:, 2], -65.535, atol=1e-4).sum())
        == stats["points_at_z_minus_65p535_max_range"]
    )
    assert s.up_source in ("estimated", "default")  # manifest up status: unknown


def test_find_frames_on_sevenscenes_folder(scene_path):
    # the registration stage reads the kitchen through find_frames (manifest not needed)
    from afford.geometry.io import find_frames

    folder = scene_path("sevenscenes_redkitchen")
    frames = find_frames(folder)
    assert len(frames) == 77 and frames.poses.shape == (77, 4, 4)
    assert frames.depth_paths[30].name == "frame-000030.depth.png"
    assert frames.depth_paths[31].name == "frame-000040.depth.png"  # natural order
    assert frames.color_paths[0].name == "frame-000000.color.jpg"
    assert (frames.intrinsics.fx, frames.intrinsics.cx, frames.intrinsics.width) == (585, 320, 640)
    assert frames.depth_scale_m == 0.001 and frames.invalid_values == (0, 65535)
    np.testing.assert_allclose(frames.poses[5], np.loadtxt(folder / "frame-000005.pose.txt"))
