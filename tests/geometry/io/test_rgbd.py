from __future__ import annotations

import json

import numpy as np
import pytest
from afford.geometry.io import (
    Intrinsics,
    SceneReadError,
    backproject,
    find_frames,
    fuse_frames,
    load_scene,
    read_color,
    read_depth,
    read_intrinsics,
)
from PIL import Image

K = Intrinsics(fx=100.0, fy=110.0, cx=15.5, cy=11.5, width=32, height=24)


def _save_depth_png(path, depth_mm: np.ndarray):
    Image.fromarray(depth_mm.astype(np.uint16)).save(path)
    return path


def _plane_depth_mm(h=24, w=32, base=1500):
    d = np.full((h, w), base, dtype=np.uint16)
    d[0, 0] = 0  # invalid
    d[1, 1] = 65535  # invalid for 7-Scenes-like data
    return d


def _pose(yaw_deg=0.0, t=(0, 0, 0)):
    a = np.radians(yaw_deg)
    T = np.eye(4)
    T[:3, :3] = [[np.cos(a), 0, np.sin(a)], [0, 1, 0], [-np.sin(a), 0, np.cos(a)]]
    T[:3, 3] = t
    return T


def _frames_folder(tmp_path, n=3, poses=True, sizes=None):
    for i in range(n):
        h, w = sizes[i] if sizes else (24, 32)
        _save_depth_png(tmp_path / f"frame-{i:06d}.depth.png", _plane_depth_mm(h, w))
        Image.fromarray(np.full((h, w, 3), 10 * i, np.uint8)).save(
            tmp_path / f"frame-{i:06d}.color.png"
        )
        if poses:
            np.savetxt(tmp_path / f"frame-{i:06d}.pose.txt", _pose(10 * i, (0.1 * i, 0, 0)))
    np.savetxt(tmp_path / "camera-intrinsics.txt", K.matrix)
    return tmp_path


def test_intrinsics_matrix_round_trip():
    assert Intrinsics.from_matrix(K.matrix, 32, 24) == K
    with pytest.raises(ValueError, match="3 x 3"):
        Intrinsics.from_matrix(np.eye(4), 1, 1)


def test_read_depth_scale_and_invalid(tmp_path):
    p = _save_depth_png(tmp_path / "d.png", _plane_depth_mm())
    d = read_depth(p, depth_scale_m=0.001, invalid_values=(0, 65535))
    assert d.dtype == np.float32 and d.shape == (24, 32)
    assert np.isnan(d[0, 0]) and np.isnan(d[1, 1])
    assert np.allclose(d[2:], 1.5)
    d0 = read_depth(p, depth_scale_m=0.001)  # default invalid (0,) keeps 65535
    assert np.isclose(d0[1, 1], 65.535)
    Image.fromarray(np.zeros((4, 4), np.uint8)).save(tmp_path / "g.png")
    with pytest.raises(SceneReadError, match="8-bit"):
        read_depth(tmp_path / "g.png", depth_scale_m=0.001)


def test_read_depth_tiff(tmp_path):
    import tifffile

    raw = _plane_depth_mm()
    tifffile.imwrite(tmp_path / "d.tiff", raw)
    np.testing.assert_array_equal(
        np.nan_to_num(read_depth(tmp_path / "d.tiff", depth_scale_m=0.001)),
        np.nan_to_num(read_depth(_save_depth_png(tmp_path / "d.png", raw), depth_scale_m=0.001)),
    )


def test_read_color_grey_and_rgba(tmp_path):
    Image.fromarray(np.full((3, 4), 7, np.uint8)).save(tmp_path / "g.png")
    Image.fromarray(np.full((3, 4, 4), 9, np.uint8)).save(tmp_path / "a.png")
    assert read_color(tmp_path / "g.png").shape == (3, 4, 3)
    assert (read_color(tmp_path / "a.png") == 9).all()


def test_backproject_pinhole():
    depth = np.full((24, 32), 2.0, dtype=np.float32)
    depth[5, 7] = np.nan
    pts = backproject(depth, K)
    assert pts.shape == (24 * 32, 3)
    i = 3 * 32 + 20  # row 3, column 20
    np.testing.assert_allclose(pts[i], [(20 - 15.5) * 2 / 100, (3 - 11.5) * 2 / 110, 2.0])
    assert np.isnan(pts[5 * 32 + 7]).all()
    with pytest.raises(ValueError, match="intrinsics are 32 x 24"):
        backproject(np.ones((10, 10)), K)


def test_find_and_fuse_frames_with_poses(tmp_path):
    folder = _frames_folder(tmp_path)
    frames = find_frames(folder)
    assert len(frames) == 3 and frames.poses.shape == (3, 4, 4)
    assert frames.intrinsics == K and frames.depth_scale_m == 0.001
    assert any("assumed 0.001" in n for n in frames.source["notes"])
    scene = fuse_frames(frames)
    hw = 24 * 32
    assert scene.n_points == 3 * hw
    assert scene.n_valid == 3 * (hw - 2)  # 0 and 65535 invalid
    np.testing.assert_allclose(scene.camera_origins, [[0, 0, 0], [0.1, 0, 0], [0.2, 0, 0]])
    # frame 1, pixel (row 4, col 9), camera point mapped by its pose
    cam = np.array([(9 - 15.5) * 1.5 / 100, (4 - 11.5) * 1.5 / 110, 1.5])
    T = _pose(10, (0.1, 0, 0))
    np.testing.assert_allclose(scene.points[hw + 4 * 32 + 9], T[:3, :3] @ cam + T[:3, 3])
    assert scene.colors is not None and (scene.colors[hw : 2 * hw] == 10).all()
    assert scene.up_source == "camera_poses"
    # every point knows the frame it was measured in, hence its sensor position
    origins = scene.point_origins()
    np.testing.assert_allclose(origins[hw + 4 * 32 + 9], [0.1, 0, 0])
    np.testing.assert_allclose(origins[2 * hw], [0.2, 0, 0])
    # caller-supplied poses (the registration stage) override the files
    moved = fuse_frames(frames, np.stack([_pose(0, (0, 0, 5))] * 3))
    np.testing.assert_allclose(moved.camera_origins[:, 2], 5)


def test_fuse_with_voxel_filter(tmp_path):
    frames = find_frames(_frames_folder(tmp_path))
    s = fuse_frames(frames, voxel_m=0.05)
    assert s.valid.all() and s.n_points < 3 * (24 * 32 - 2)
    assert any("voxel-filtered" in n for n in s.source["notes"])
    assert s.point_origins() is None  # voxels mix frames: no per-point sensor


def test_frames_without_poses(tmp_path):
    folder = _frames_folder(tmp_path, poses=False)
    with pytest.raises(SceneReadError, match="afford register") as err:
        load_scene(folder)
    assert "\n" not in str(err.value)
    with pytest.raises(SceneReadError, match="afford register"):
        fuse_frames(find_frames(folder))
    one = load_scene(folder, max_frames=1)  # one frame needs no registration
    assert one.n_points == 24 * 32 and one.source["frame"] == "camera_optical"


def test_frames_of_different_sizes(tmp_path):
    folder = _frames_folder(tmp_path, sizes=[(24, 32), (24, 32), (20, 30)])
    with pytest.raises(SceneReadError, match="30 x 20 px, expected 32 x 24") as err:
        load_scene(folder)
    assert err.value.path.endswith("frame-000002.depth.png")


def test_missing_intrinsics_and_partial_poses(tmp_path):
    folder = _frames_folder(tmp_path)
    (folder / "frame-000001.pose.txt").unlink()
    with pytest.raises(SceneReadError, match="no pose file") as err:
        find_frames(folder)
    assert err.value.path.endswith("frame-000001.depth.png")
    (folder / "camera-intrinsics.txt").unlink()
    for p in folder.glob("*.pose.txt"):
        p.unlink()
    with pytest.raises(SceneReadError, match="need intrinsics"):
        find_frames(folder)


def test_bad_pose_file(tmp_path):
    folder = _frames_folder(tmp_path)
    T = np.eye(4)
    T[0, 0] = 2.0
    np.savetxt(folder / "frame-000002.pose.txt", T)
    with pytest.raises(SceneReadError, match="not a rigid transform") as err:
        find_frames(folder)
    assert err.value.path.endswith("frame-000002.pose.txt")


def test_intrinsics_json_yaml_and_xml(tmp_path):
    (tmp_path / "intrinsics.json").write_text(
        json.dumps({"fx": 500, "fy": 501, "cx": 319.5, "cy": 239.5, "depth_scale": 0.0002})
    )
    k, scale = read_intrinsics(tmp_path / "intrinsics.json", width=640, height=480)
    assert (k.fx, k.fy, k.cx, k.cy, k.width, scale) == (500, 501, 319.5, 239.5, 640, 0.0002)
    (tmp_path / "o3d.json").write_text(
        json.dumps(
            {"width": 64, "height": 48, "intrinsic_matrix": [50, 0, 0, 0, 51, 0, 31.5, 23.5, 1]}
        )
    )
    k, _ = read_intrinsics(tmp_path / "o3d.json")
    assert (k.fx, k.fy, k.cx, k.cy, k.height) == (50, 51, 31.5, 23.5, 48)
    (tmp_path / "intrinsics.yaml").write_text("fx: 1\nfy: 2\ncx: 3\n")
    with pytest.raises(SceneReadError, match="lacks cy"):
        read_intrinsics(tmp_path / "intrinsics.yaml", width=1, height=1)
    (tmp_path / "calib.xml").write_text(
        '<?xml version="1.0"?><opencv_storage><RGB_intrinsic_params type_id="opencv-matrix">'
        "<rows>3</rows><cols>3</cols><dt>d</dt><data>9 0 1 0 9 2 0 0 1</data>"
        '</RGB_intrinsic_params><IR_intrinsic_params type_id="opencv-matrix"><rows>3</rows>'
        "<cols>3</cols><dt>d</dt><data>5 0 3 0 6 4 0 0 1</data></IR_intrinsic_params>"
        "</opencv_storage>"
    )
    k, _ = read_intrinsics(tmp_path / "calib.xml", width=8, height=8)
    assert (k.fx, k.fy, k.cx, k.cy) == (5, 6, 3, 4)


def test_json_intrinsics_folder_with_depth_scale(tmp_path):
    _save_depth_png(tmp_path / "depth_0.png", _plane_depth_mm(base=5000))
    (tmp_path / "intrinsics.json").write_text(
        json.dumps({"fx": 100, "fy": 110, "cx": 15.5, "cy": 11.5, "depth_scale": 0.0002})
    )
    s = load_scene(tmp_path)
    assert np.allclose(s.points[s.valid][:, 2], 1.0)  # 5000 x 0.2 mm
    assert s.source["format"] == "rgbd"


def test_depth_read_again_follows_the_file(tmp_path):
    """The first depth image is read three times per load and decoded once: a second read
    returns the same values in a fresh array, and a file rewritten in place (same name, same
    size) is decoded again."""
    from afford.geometry.io.images import read_depth_raw

    p = _save_depth_png(tmp_path / "d.png", _plane_depth_mm())
    first = read_depth_raw(p)
    again = read_depth_raw(p)
    assert again is not first and np.array_equal(again, first)
    again[:] = 7  # the caller's copy: the next read is not affected
    assert np.array_equal(read_depth_raw(p), first)
    _save_depth_png(p, _plane_depth_mm(base=1600))
    assert read_depth_raw(p)[5, 5] == 1600
    d = read_depth(p, depth_scale_m=0.001)
    assert np.isclose(d[5, 5], 1.6)
    p.write_bytes(b"\x89PNG\r\n\x1a\n garbage")  # corrupt now: the error, not the old image
    with pytest.raises(SceneReadError, match="cannot read the image"):
        read_depth_raw(p)
