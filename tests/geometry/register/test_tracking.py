"""Frame-to-model tracking (issue 14): the local map, the pyramid and the robust kernel, the
fittest-start fallback, and every-10th-frame tracking on the 7-Scenes kitchen."""

from __future__ import annotations

import numpy as np
import pytest
from _kitchen import kitchen
from _register_synth import CAMERA, render, trajectory
from afford.geometry.register import (
    OdometryParams,
    absolute_trajectory_error,
    rgbd_odometry,
)


@pytest.fixture(scope="module")
def synth():
    poses = trajectory(8, step_m=0.015, step_deg=0.8)
    depths = [render(p, rng=i) for i, p in enumerate(poses)]
    return depths, np.linalg.inv(poses[0]) @ poses


def test_new_params_are_checked():
    with pytest.raises(ValueError, match="icp_kernel"):
        OdometryParams(icp_kernel="cauchy")
    with pytest.raises(ValueError, match="icp_levels"):
        OdometryParams(icp_levels=0)


def test_frame_to_model_is_the_default_and_zero_keyframes_restores_frame_to_frame(synth):
    depths, gt = synth
    model = rgbd_odometry(depths, CAMERA)
    assert [s.method for s in model.status] == ["first"] + ["model"] * (len(depths) - 1)
    old = rgbd_odometry(
        depths,
        CAMERA,
        config=OdometryParams(
            local_map_keyframes=0, icp_levels=2, icp_kernel="none", coarse_distance_m=0.15
        ),
    )
    assert {s.method for s in old.status[1:]} == {"icp"}
    for r in (model, old):
        assert absolute_trajectory_error(r.poses, gt, align=False).rmse_m < 0.01


@pytest.mark.parametrize("kernel", ["tukey", "huber", "none"])
@pytest.mark.parametrize("levels", [1, 3])
def test_each_kernel_and_pyramid_tracks_the_synthetic_room(synth, kernel, levels):
    depths, gt = synth
    cfg = OdometryParams(icp_kernel=kernel, icp_levels=levels)
    r = rgbd_odometry(depths, CAMERA, config=cfg)
    assert r.n_skipped == 0
    assert absolute_trajectory_error(r.poses, gt, align=False).rmse_m < 0.01


def test_large_steps_in_the_synthetic_room():
    # 8 cm and 5 deg per frame: every frame tracked, no frame-to-frame fallback needed
    poses = trajectory(8, step_m=0.08, step_deg=5.0)
    depths = [render(p, rng=i) for i, p in enumerate(poses)]
    r = rgbd_odometry(depths, CAMERA)
    assert r.n_skipped == 0
    assert {s.method for s in r.status[1:]} == {"model"}
    gt = np.linalg.inv(poses[0]) @ poses
    # measured: 4.9 mm
    assert absolute_trajectory_error(r.poses, gt, align=False).rmse_m < 0.01


def test_a_view_of_one_bare_plane_is_tracked_with_a_warning():
    # 12 cm and 8 deg per frame: the camera ends up facing the bare right wall (frames 7-9),
    # where translation along the wall is unobservable from depth (measured: 16 and 40 cm step
    # errors at fitness 1.00); those frames are tracked but named in a warning
    poses = trajectory(10, step_m=0.12, step_deg=8.0)
    depths = [render(p, rng=i) for i, p in enumerate(poses)]
    names = [f"f{i}.png" for i in range(len(depths))]
    r = rgbd_odometry(depths, CAMERA, names=names)
    flagged = [n for n in names if any(w.startswith(f"{n}:") for w in r.warnings)]
    assert flagged == ["f7.png", "f8.png", "f9.png"]
    assert all("ill-constrained" in w for w in r.warnings)
    assert r.tracked[7:].all()
    quiet = rgbd_odometry(depths, CAMERA, config=OdometryParams(min_normal_spread=0.0))
    assert quiet.warnings == ()
    # a warning only: the same poses (to the last bits of open3d's multi-threaded sums)
    np.testing.assert_allclose(quiet.poses, r.poses, atol=1e-9)


# -- the real 7-Scenes kitchen: tuned on frames 0-240, 250-490 held out ------------------------
def _every_10th(scene_path, lo: int, hi: int, step: int = 10):
    """Frames lo, lo + step, ... <= hi (multiples of 10)."""
    return kitchen(scene_path, lambda i: i % 10 == 0 and lo <= i <= hi and (i - lo) % step == 0)


@pytest.mark.scenes
@pytest.mark.slow
@pytest.mark.parametrize(
    ("lo", "hi", "bound_m"),
    [
        (0, 240, 0.03),  # the tuning half; measured 2.4 cm (3.1 cm before issue 14)
        (250, 490, 0.05),  # held out, never tuned on; measured 3.9 cm (4.3 cm before)
    ],
)
def test_kitchen_every_tenth_frame_halves(scene_path, lo, hi, bound_m):
    depths, gt, cam = _every_10th(scene_path, lo, hi)
    assert len(depths) == 25
    r = rgbd_odometry(depths, cam)
    assert r.n_skipped == 0
    assert r.warnings == ()  # no frame close to one plane (normal spread >= 0.1 on the kitchen)
    assert absolute_trajectory_error(r.poses, gt).rmse_m < bound_m


@pytest.mark.scenes
@pytest.mark.slow
@pytest.mark.parametrize(
    "params",
    [
        {},  # measured 2.2 cm
        # two levels: ICP from the last pose alone accepts a 61 cm wrong step at frame 220
        # (fitness 0.53, ATE 19 cm); the fittest of the fallback starts tracks it (2.2 cm)
        {"icp_levels": 2, "coarse_distance_m": 0.15},
    ],
)
def test_kitchen_every_thirtieth_frame_no_wrong_minimum(scene_path, params):
    # frames 10, 40, ..., 220 (1 Hz), from the tuning half
    depths, gt, cam = _every_10th(scene_path, 10, 240, step=30)
    assert len(depths) == 8
    r = rgbd_odometry(depths, cam, config=OdometryParams(**params))
    assert r.n_skipped == 0
    assert absolute_trajectory_error(r.poses, gt).rmse_m < 0.035
