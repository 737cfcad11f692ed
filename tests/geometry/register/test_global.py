"""Global registration (FPFH + RANSAC + ICP): synthetic room and the real 3DMatch pair."""

from __future__ import annotations

import numpy as np
import pytest
from afford.geometry.register import RegisterInputError, global_register, rotation_angle_deg
from scipy.spatial.transform import Rotation


def _errors(T, gt):
    E = np.linalg.inv(gt) @ T
    return rotation_angle_deg(E[:3, :3]), float(np.linalg.norm(E[:3, 3]))


def _room_cloud(rng: np.random.Generator) -> np.ndarray:
    """Sampled surfaces of an L-shaped room corner with furniture-like boxes (metres)."""
    parts = []

    def rect(origin, a, b, n):
        s = rng.random((n, 2))
        parts.append(origin + s[:, :1] * a + s[:, 1:] * b)

    rect(np.array([0, 0, 0.0]), np.array([4.0, 0, 0]), np.array([0, 3.0, 0]), 12000)  # floor
    rect(np.array([0, 0, 0.0]), np.array([4.0, 0, 0]), np.array([0, 0, 2.5]), 9000)  # wall
    rect(np.array([0, 0, 0.0]), np.array([0, 3.0, 0]), np.array([0, 0, 2.5]), 7000)  # wall
    for lo, size in (((1.0, 1.0, 0.0), (0.8, 0.6, 0.75)), ((2.8, 0.2, 0.0), (0.5, 0.5, 1.6)),
                     ((0.2, 2.0, 0.0), (0.4, 0.7, 0.45))):  # fmt: skip
        lo, size = np.array(lo), np.array(size)
        ex, ey, ez = np.diag(size)
        for o, a, b in (
            (lo + ez, ex, ey),
            (lo, ex, ez),
            (lo + ey, ex, ez),
            (lo, ey, ez),
            (lo + ex, ey, ez),
        ):
            rect(o, a, b, 1500)
    pts = np.vstack(parts)
    return pts + rng.normal(0, 0.003, pts.shape)


def test_synthetic_room_recovered_from_a_large_motion():
    rng = np.random.default_rng(0)
    ref = _room_cloud(rng)
    gt = np.eye(4)
    gt[:3, :3] = Rotation.from_euler("zyx", [70, 10, -5], degrees=True).as_matrix()
    gt[:3, 3] = [1.5, -0.7, 0.3]
    # src is a different sampling of the same room, expressed so that ref = gt @ src
    src_world = _room_cloud(rng)
    src = (src_world - gt[:3, 3]) @ gt[:3, :3]
    r = global_register(src, ref, voxel_m=0.05, seed=0)
    rot, trans = _errors(r.T, gt)
    assert rot < 1.0
    assert trans < 0.03
    assert r.fitness > 0.5


def test_bad_input_is_a_register_input_error():
    with pytest.raises(RegisterInputError, match="expected an \\(N, 3\\) cloud"):
        global_register(np.zeros((10, 2)), np.zeros((10, 3)))
    with pytest.raises(RegisterInputError, match="voxel_m"):
        global_register(np.zeros((10, 3)), np.zeros((10, 3)), voxel_m=0)
    with pytest.raises(RegisterInputError, match="no points"):
        global_register(np.full((10, 3), np.nan), np.zeros((10, 3)))


@pytest.mark.scenes
def test_3dmatch_pair_within_target(scene_path):
    d = scene_path("geotransformer_3dmatch_pair")
    src, ref, gt = np.load(d / "src.npy"), np.load(d / "ref.npy"), np.load(d / "gt.npy")
    r = global_register(src, ref, voxel_m=0.05, seed=0)
    rot, trans = _errors(r.T, gt)
    # measured 0.1-0.5 deg, 7.4-8.2 cm over seeds 0-2 and voxels 2.5-5 cm (targets 5 deg, 10 cm).
    # ICP started *at* the ground truth also slides 6-9 cm to a better-fitting alignment.
    assert rot < 2.0
    assert trans < 0.10
    # deterministic mode: same seed, same answer
    a = global_register(src, ref, voxel_m=0.05, seed=3, deterministic=True)
    b = global_register(src, ref, voxel_m=0.05, seed=3, deterministic=True)
    np.testing.assert_allclose(a.T, b.T, atol=1e-9)
