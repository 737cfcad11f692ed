"""TUM files, rigid alignment, ATE and RPE."""

from __future__ import annotations

import numpy as np
import pytest
from afford.geometry.register.trajectory import (
    TrajectoryFormatError,
    absolute_trajectory_error,
    align_rigid,
    read_tum,
    relative_pose_error,
    rotation_angle_deg,
    tum_rows_from_poses,
    write_tum,
)
from scipy.spatial.transform import Rotation


def _random_poses(n: int, rng: np.random.Generator) -> np.ndarray:
    T = np.tile(np.eye(4), (n, 1, 1))
    T[:, :3, :3] = Rotation.random(n, random_state=rng.integers(1 << 31)).as_matrix()
    T[:, :3, 3] = rng.normal(0, 1.0, (n, 3))
    return T


def test_tum_quaternion_is_xyzw():
    T = np.eye(4)
    T[:3, :3] = Rotation.from_euler("z", 90, degrees=True).as_matrix()
    T[:3, 3] = [1.0, 2.0, 3.0]
    row = tum_rows_from_poses([5.0], T[None])[0]
    s = np.sqrt(0.5)
    np.testing.assert_allclose(row, [5.0, 1.0, 2.0, 3.0, 0.0, 0.0, s, s], atol=1e-12)


def test_tum_round_trip_skips_nan(tmp_path):
    rng = np.random.default_rng(1)
    T = _random_poses(6, rng)
    T[2] = np.nan
    n = write_tum(tmp_path / "t.txt", np.arange(6) * 0.5, T)
    assert n == 5
    ts, back = read_tum(tmp_path / "t.txt")
    np.testing.assert_allclose(ts, [0.0, 0.5, 1.5, 2.0, 2.5])
    np.testing.assert_allclose(back, T[[0, 1, 3, 4, 5]], atol=1e-8)


def test_read_tum_names_file_and_line(tmp_path):
    p = tmp_path / "bad.txt"
    p.write_text("# header\n0 0 0 0 0 0 0 1\n1 0 0 0 0 0 1\n")
    with pytest.raises(TrajectoryFormatError, match=r"bad\.txt:3: expected 8 values"):
        read_tum(p)
    p.write_text("0 0 0 0 0 0 0 0\n")
    with pytest.raises(TrajectoryFormatError, match=r":1: .*zero quaternion"):
        read_tum(p)


def test_align_rigid_recovers_transform_far_from_origin():
    rng = np.random.default_rng(2)
    src = rng.normal(0, 1, (50, 3)) + 1000.0
    T = _random_poses(1, rng)[0]
    dst = src @ T[:3, :3].T + T[:3, 3]
    np.testing.assert_allclose(align_rigid(src, dst), T, atol=1e-8)


def test_ate_is_zero_for_a_rigidly_moved_trajectory_and_not_scale_invariant():
    rng = np.random.default_rng(3)
    gt = _random_poses(20, rng)
    M = _random_poses(1, rng)[0]
    est = M @ gt
    assert absolute_trajectory_error(est, gt).rmse_m < 1e-9
    assert absolute_trajectory_error(est, gt, align=False).rmse_m > 0.1
    scaled = est.copy()
    scaled[:, :3, 3] *= 1.1  # no scale in the alignment: a 10 % scale error shows
    assert absolute_trajectory_error(scaled, gt).rmse_m > 0.05


def test_ate_known_value_and_nan_frames():
    gt = np.tile(np.eye(4), (4, 1, 1))
    gt[:, 0, 3] = [0.0, 1.0, 2.0, 3.0]
    est = gt.copy()
    est[1, 1, 3] = 0.1
    est[3] = np.nan
    r = absolute_trajectory_error(est, gt, align=False)
    assert r.n_poses == 3
    assert r.rmse_m == pytest.approx(np.sqrt(0.01 / 3))


def test_rpe_translation_and_rotation_per_step():
    n = 10
    gt = np.tile(np.eye(4), (n, 1, 1))
    gt[:, 0, 3] = np.arange(n) * 0.1
    est = gt.copy()
    R = Rotation.from_euler("x", 1.0, degrees=True).as_matrix()
    for i in range(1, n):  # each step has 1 deg of extra rotation and 1 cm of extra translation
        step = np.eye(4)
        step[:3, :3] = R
        step[:3, 3] = [0.11, 0.0, 0.0]
        est[i] = est[i - 1] @ step
    r = relative_pose_error(est, gt)
    assert r.n_pairs == n - 1
    assert r.rot_rmse_deg == pytest.approx(1.0, abs=1e-6)
    assert r.trans_rmse_m == pytest.approx(0.01, abs=1e-6)
    # invariant to a rigid change of the world frame
    M = _random_poses(1, np.random.default_rng(4))[0]
    r2 = relative_pose_error(M @ est, gt)
    assert r2.trans_rmse_m == pytest.approx(r.trans_rmse_m, abs=1e-9)


def test_rotation_angle_of_slightly_non_orthonormal_matrix():
    R = Rotation.from_euler("y", 0.05, degrees=True).as_matrix() * (1 + 1e-4)
    assert rotation_angle_deg(R) == pytest.approx(0.05, abs=1e-3)
