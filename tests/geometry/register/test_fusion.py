"""Fusion of posed frames (voxel filter, TSDF) and the PLY writer."""

from __future__ import annotations

import numpy as np
import pytest
from _register_synth import BOXES, CAMERA, ROOM, render, trajectory
from afford.geometry.register import RegisterInputError, fuse_tsdf, fuse_voxels, write_ply


def _surface_distance(p: np.ndarray) -> np.ndarray:
    """Distance of points to the nearest surface of the synthetic room (walls and boxes)."""
    lo, hi = ROOM
    d = np.min(np.abs(np.concatenate([p - lo, hi - p], axis=1)), axis=1)  # to the room walls
    for blo, bhi in BOXES:  # distance to each box (outside) or to its faces (inside)
        q = np.maximum(np.maximum(blo - p, p - bhi), 0.0)
        outside = np.linalg.norm(q, axis=1)
        inside = np.min(np.abs(np.concatenate([p - blo, bhi - p], axis=1)), axis=1)
        is_in = np.all((p >= blo) & (p <= bhi), axis=1)
        d = np.minimum(d, np.where(is_in, inside, outside))
    return d


@pytest.fixture(scope="module")
def posed():
    poses = trajectory(4, step_m=0.05, step_deg=3.0)
    return [render(p, rng=i, noise_m=0.0005) for i, p in enumerate(poses)], poses


@pytest.mark.parametrize("fuse", [fuse_voxels, fuse_tsdf])
def test_fused_points_lie_on_the_surfaces(posed, fuse):
    depths, poses = posed
    poses = poses.copy()
    poses[2] = np.nan  # a skipped frame is left out, not fused at a made-up pose
    scene = fuse(depths, poses, CAMERA, voxel_m=0.02)
    assert scene.n_points > 5_000
    assert scene.source["skipped_frames"] == 1
    assert scene.source["frames_used"] == [0, 1, 3]
    d = _surface_distance(scene.points)
    assert np.percentile(d, 95) < 0.02
    assert scene.camera_origins.shape == (3, 3)
    assert abs(np.linalg.norm(scene.up) - 1) < 1e-9


def test_voxel_fusion_thins_to_one_point_per_voxel(posed):
    depths, poses = posed
    scene = fuse_voxels(depths, poses, CAMERA, voxel_m=0.05)
    keys = np.floor(scene.points / 0.05).astype(np.int64)
    # the mean of a voxel stays in it, so distinct voxels >= points * 0.9 (means near edges move)
    assert len(np.unique(keys, axis=0)) >= 0.9 * scene.n_points


def test_fusion_bad_input(posed):
    depths, poses = posed
    with pytest.raises(RegisterInputError, match="poses"):
        fuse_voxels(depths, poses[:, :3], CAMERA)
    with pytest.raises(RegisterInputError, match="more depth frames than poses"):
        fuse_voxels(depths, poses[:2], CAMERA)
    with pytest.raises(RegisterInputError, match="voxel_m"):
        fuse_tsdf(depths, poses, CAMERA, voxel_m=-1)


def test_write_ply_round_trip(tmp_path):
    from afford.geometry.io.ply import read_ply

    rng = np.random.default_rng(0)
    pts = rng.normal(size=(100, 3))
    pts[5] = np.nan
    cols = rng.integers(0, 256, (100, 3), dtype=np.uint8)
    assert write_ply(tmp_path / "c.ply", pts, cols) == 99
    back = read_ply(tmp_path / "c.ply")
    keep = np.isfinite(pts).all(axis=1)
    np.testing.assert_allclose(back.points, pts[keep].astype(np.float32), rtol=0, atol=1e-6)
    np.testing.assert_array_equal(back.colors, cols[keep])
    assert (tmp_path / "c.ply").read_bytes().startswith(b"ply\nformat binary_little_endian 1.0\n")
