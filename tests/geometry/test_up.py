from __future__ import annotations

import numpy as np
import pytest
import yaml
from afford.geometry.io import load_scene, read_cloud
from afford.geometry.up import estimate_up, frame_prior, pose_up, resolve_up


def _angle_deg(a, b):
    a, b = np.asarray(a, float), np.asarray(b, float)
    return float(
        np.degrees(np.arccos(np.clip(a @ b / np.linalg.norm(a) / np.linalg.norm(b), -1, 1)))
    )


def _rot(axis, deg):
    axis = np.asarray(axis, float) / np.linalg.norm(axis)
    a = np.radians(deg)
    K = np.array([[0, -axis[2], axis[1]], [axis[2], 0, -axis[0]], [-axis[1], axis[0], 0]])
    return np.eye(3) + np.sin(a) * K + (1 - np.cos(a)) * K @ K


def _office(seed=0):
    """z-up: a floor, a bigger wall, a box on the floor (metres)."""
    rng = np.random.default_rng(seed)
    floor = np.column_stack([rng.uniform(-1.5, 1.5, 6000), rng.uniform(0, 3, 6000),
                             rng.normal(0, 0.004, 6000)])  # fmt: skip
    wall = np.column_stack([rng.uniform(-1.5, 1.5, 9000), np.full(9000, 3.0) +
                            rng.normal(0, 0.004, 9000), rng.uniform(0, 2.5, 9000)])  # fmt: skip
    box = np.column_stack([rng.uniform(-0.2, 0.2, 800), rng.uniform(1, 1.4, 800),
                           rng.uniform(0, 0.4, 800)])  # fmt: skip
    return np.vstack([floor, wall, box])


def test_frame_prior():
    assert np.allclose(frame_prior("camera_optical"), [0, -1, 0])
    assert np.allclose(frame_prior("world_z_up"), [0, 0, 1])
    assert frame_prior("sensor_minus_z_forward") is None and frame_prior(None) is None


@pytest.mark.parametrize("tilt_deg", [0.0, 20.0, 38.0])
def test_estimate_up_in_a_tilted_camera_frame(tilt_deg):
    # camera_optical-like: up = -y, camera pitched down by tilt_deg; the wall is the largest plane
    # (at 45 deg floor and wall are equally tilted from -y: inherently ambiguous)
    pts = _office()
    R = _rot([1, 0, 0], 90 + tilt_deg)  # world z-up -> camera y-down
    true_up = R @ [0, 0, 1]
    cam = pts @ R.T + [0, 0.5, 2]
    up, info = estimate_up(cam, prior=[0, -1, 0], rng=1)
    assert _angle_deg(up, true_up) < 1.0
    assert info["n_inliers"] > 1000 and info["tilt_from_prior_deg"] == pytest.approx(
        tilt_deg, abs=1
    )


def test_estimate_up_without_prior_orients_towards_the_scene():
    pts = _office()[:6800]  # floor + box only: the floor is the largest plane
    flipped = pts @ _rot([1, 1, 0], 180).T  # up is now -z... in the rotated frame
    up, _ = estimate_up(flipped, rng=0)
    assert _angle_deg(up, _rot([1, 1, 0], 180) @ [0, 0, 1]) < 1.0


def test_estimate_up_is_seeded_and_handles_nan():
    pts = _office()
    pts[::5] = np.nan
    a, _ = estimate_up(pts, prior=[0, 0, 1], rng=3)
    b, _ = estimate_up(pts, prior=[0, 0, 1], rng=3)
    np.testing.assert_array_equal(a, b)
    assert _angle_deg(a, [0, 0, 1]) < 1.0


def test_estimate_up_reports_failure():
    up, info = estimate_up(np.zeros((2, 3)))
    assert up is None and "2 finite points" in info["reason"]
    rng = np.random.default_rng(0)
    blob = rng.uniform(-1, 1, size=(3000, 3))  # no plane at all
    up, info = estimate_up(blob, prior=[0, 0, 1], rng=0)
    assert up is None and "reason" in info


def test_resolve_up_sources():
    pts = _office()
    valid = np.ones(len(pts), bool)
    assert resolve_up(pts, valid, up=[0, 0, 5])[1] == "given"
    vec, src = resolve_up(pts, valid, manifest_up=[0, 0.1, 1])
    assert src == "manifest" and np.isclose(np.linalg.norm(vec), 1)
    vec, src = resolve_up(pts, valid, up="auto", manifest_up=[1, 0, 0], frame="world_z_up")
    assert src == "estimated" and _angle_deg(vec, [0, 0, 1]) < 1
    # cameras pitched down 30 deg, looking along +y/-x: mean -y is 30 deg off; plane refines it
    poses = []
    for yaw in (0, 40, 80):
        T = np.eye(4)
        T[:3, :3] = _rot([0, 0, 1], yaw) @ _rot([1, 0, 0], -(90 + 30))
        poses.append(T)
    poses = np.stack(poses)
    assert 25 < _angle_deg(pose_up(poses), [0, 0, 1]) < 35
    vec, src = resolve_up(pts, valid, camera_poses=poses)
    assert src == "camera_poses" and _angle_deg(vec, [0, 0, 1]) < 1
    blob = np.random.default_rng(0).uniform(-1, 1, size=(3000, 3))
    vec, src = resolve_up(blob, None, frame="camera_optical")
    assert src == "default" and np.allclose(vec, [0, -1, 0])


def _manifest(folder):
    return yaml.safe_load((folder / "scene.yaml").read_text())


@pytest.mark.scenes
@pytest.mark.parametrize(
    "scene_id",
    ["pcl_office1", "pcl_table_scene_mug", "pcl_milk_cartoon_clorox", "pcl_region_growing_rgb",
     "mosd_learn0", "mosd_learn33", "mosd_test24", "mosd_test55"],
)  # fmt: skip
def test_estimated_up_agrees_with_manifest(scene_path, scene_id):
    folder = scene_path(scene_id)
    man = _manifest(folder)
    cloud = read_cloud(folder / next(f["path"] for f in man["files"] if f["role"] == "cloud"))
    valid = np.isfinite(cloud.points).all(axis=1)
    vec, src = resolve_up(cloud.points, valid, up="auto", frame="camera_optical")
    assert src == "estimated"
    assert _angle_deg(vec, man["up_direction"]["vector"]) < 5.0


@pytest.mark.scenes
def test_sevenscenes_camera_pose_up_agrees_with_gravity(scene_path):
    folder = scene_path("sevenscenes_redkitchen")
    gravity_up = _manifest(folder)["up_direction"]["vector_world"]
    scene = load_scene(folder, max_frames=5, up=None)  # manifest up; points fused with GT poses
    poses = np.stack([np.loadtxt(folder / f"frame-{i:06d}.pose.txt") for i in range(5)])
    vec, src = resolve_up(scene.points, scene.valid, camera_poses=poses)
    assert src == "camera_poses"
    assert _angle_deg(vec, gravity_up) < 5.0
    # the raw mean camera -y axis is off by the Kinect's downward pitch (~28 deg here)
    assert 20 < _angle_deg(pose_up(poses), gravity_up) < 35
