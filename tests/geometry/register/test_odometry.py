"""RGB-D odometry: synthetic room, bad frames, and the real 7-Scenes kitchen."""

from __future__ import annotations

import numpy as np
import pytest
from _kitchen import kitchen
from _register_synth import CAMERA, render, trajectory
from afford.geometry.register import (
    OdometryParams,
    RegisterInputError,
    absolute_trajectory_error,
    relative_pose_error,
    rgbd_odometry,
)

N_SYNTH = 12


@pytest.fixture(scope="module")
def synth():
    poses = trajectory(N_SYNTH, step_m=0.015, step_deg=0.8)
    depths = [render(p, rng=i) for i, p in enumerate(poses)]
    gt = np.linalg.inv(poses[0]) @ poses  # world = first camera, as the odometry reports it
    return depths, gt


def test_synthetic_trajectory(synth):
    depths, gt = synth
    r = rgbd_odometry(depths, CAMERA)
    assert r.n_skipped == 0
    assert all(s.tracked for s in r.status)
    assert r.status[0].method == "first"
    ate = absolute_trajectory_error(r.poses, gt, align=False)
    assert ate.rmse_m < 0.01
    assert relative_pose_error(r.poses, gt).rot_rmse_deg < 0.3
    assert r.keyframes[0] == 0


@pytest.mark.parametrize("kind", ["invalid", "random"])
def test_untrackable_frame_is_reported_and_skipped(synth, kind):
    depths, gt = synth
    rng = np.random.default_rng(5)
    bad = (
        np.full_like(depths[0], np.nan)
        if kind == "invalid"
        else rng.uniform(0.5, 4.0, depths[0].shape).astype(np.float32)
    )
    seq = [*depths[:6], bad, *depths[6:]]
    names = [f"f{i}.png" for i in range(len(seq))]
    r = rgbd_odometry(seq, CAMERA, names=names)
    st = r.status[6]
    assert not st.tracked
    assert st.method == "skipped"
    assert st.reason
    assert np.isnan(r.poses[6]).all()  # no pose is invented for it
    assert len(r.warnings) == 1
    assert "f6.png" in r.warnings[0]
    assert r.n_skipped == 1
    # the other frames still track, across the gap, with no jump
    est = np.delete(r.poses, 6, axis=0)
    assert absolute_trajectory_error(est, gt, align=False).rmse_m < 0.01


def test_frame_of_another_size_raises(synth):
    depths, _ = synth
    small = depths[1][::2, ::2]
    with pytest.raises(RegisterInputError, match=r"f1\.png: depth image is 160x120 .* 320x240"):
        rgbd_odometry([depths[0], small], CAMERA, names=["f0.png", "f1.png"])


def test_integer_depth_and_empty_sequence_raise(synth):
    depths, _ = synth
    with pytest.raises(RegisterInputError, match="float metres"):
        rgbd_odometry([(depths[0] * 1000).astype(np.uint16)], CAMERA)
    with pytest.raises(RegisterInputError, match="no depth frames"):
        rgbd_odometry([], CAMERA)


def test_config_is_checked():
    with pytest.raises(ValueError, match="method"):
        OdometryParams(method="magic")
    with pytest.raises(ValueError, match="voxel_m"):
        OdometryParams(voxel_m=0)


# -- the real 7-Scenes kitchen ------------------------------------------------------------------
def _kitchen(scene_path, which: str):
    if which == "consecutive":
        return kitchen(scene_path, lambda i: i < 30)
    return kitchen(scene_path, lambda i: i % 10 == 0)


@pytest.mark.scenes
def test_kitchen_consecutive_frames(scene_path):
    depths, gt, cam = _kitchen(scene_path, "consecutive")
    assert len(depths) == 30
    r = rgbd_odometry(depths, cam)
    assert r.n_skipped == 0
    ate = absolute_trajectory_error(r.poses, gt)
    rpe = relative_pose_error(r.poses, gt)
    # measured: ATE 3.2 mm, RPE 2.3 mm / 0.075 deg per frame (target ATE <= 5 cm)
    assert ate.rmse_m < 0.01
    assert rpe.trans_rmse_m < 0.005
    assert rpe.rot_rmse_deg < 0.2


@pytest.mark.scenes
@pytest.mark.slow
def test_kitchen_every_tenth_frame(scene_path):
    depths, gt, cam = _kitchen(scene_path, "every10")
    assert len(depths) == 50
    r = rgbd_odometry(depths, cam)
    assert r.n_skipped == 0
    assert len(r.loop_closures) > 0
    ate = absolute_trajectory_error(r.poses, gt)
    ate_odo = absolute_trajectory_error(r.poses_odometry, gt)
    # measured: ATE 5.6 cm after the pose graph (5.6 cm odometry only), RPE 1.5 cm / 0.48 deg
    # (before issue 14's frame-to-model tracking: 7.2 cm, 8.3 cm, 1.6 cm / 0.49 deg)
    assert ate.rmse_m < 0.07
    assert ate.rmse_m < ate_odo.rmse_m + 0.01
    assert relative_pose_error(r.poses, gt).trans_rmse_m < 0.02


def test_too_large_motion_is_a_failure_not_a_jump(synth):
    depths, _ = synth
    cfg = OdometryParams(max_step_translation_m=0.005, relocalize=False)  # steps are 1.5 cm
    r = rgbd_odometry(depths[:3], CAMERA, config=cfg)
    assert [s.tracked for s in r.status] == [True, False, False]
    assert "exceeds" in r.status[1].reason
    assert np.isnan(r.poses[1:]).all()


def test_first_frame_invalid_next_one_is_the_origin(synth):
    depths, gt = synth
    seq = [np.full_like(depths[0], np.nan), *depths[:4]]
    r = rgbd_odometry(seq, CAMERA)
    assert not r.status[0].tracked
    assert "valid depth pixels" in r.status[0].reason
    assert r.status[1].method == "first"
    np.testing.assert_allclose(r.poses[1], np.eye(4))
    assert absolute_trajectory_error(r.poses[1:], gt[:4], align=False).rmse_m < 0.01


def test_the_old_name_odometry_config_warns_and_is_odometry_params():
    import afford.geometry.register as register

    with pytest.deprecated_call(match="OdometryParams"):
        old = register.OdometryConfig
    assert old is OdometryParams
