"""The grid path's residual stages: Algorithm 1 on the pixels no grid primitive took, the thin
pass on moment normals, the rims joined by distance; and the moment normals themselves."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
from _generated_parts import part_of
from afford.geometry.decompose import ExtractParams
from afford.geometry.organised import GridParams, extract_organised
from afford.geometry.organised.residual import block_normals, residual_pass
from afford.geometry.primitives import Cylinder, Sphere

synthetic = pytest.importorskip("afford.geometry.synthetic")
SCENES = Path(__file__).resolve().parents[3].parent / "shared" / "scenes"
NO_ATT = ExtractParams(attachment=False)
CLUTTER = ExtractParams(attachment=False, grid_clutter=True)
GRID_ONLY = GridParams(residual_pass=False, thin_pass=False, join_rims=False)


def test_block_normals_of_a_plane_and_a_sphere_face_the_sensor():
    rng = np.random.default_rng(0)
    plane = np.c_[rng.uniform(-0.5, 0.5, (4000, 2)), np.full(4000, 2.0)]
    plane[:, 2] += rng.normal(0, 0.001, 4000)
    d = rng.normal(size=(4000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d[:, 2] = -np.abs(d[:, 2])  # the hemisphere facing the sensor at the origin
    centre = np.array([0.0, 0.0, 1.0])
    ball = centre + 0.2 * d
    pts = np.r_[plane, ball]
    n = block_normals(pts, radius_m=0.035, camera_origins=np.zeros(3))
    assert np.isfinite(n).all()
    assert (np.einsum("ij,ij->i", n, -pts) > 0).all()  # towards the sensor
    plane_err = np.rad2deg(np.arccos(np.clip(-n[:4000, 2], -1, 1)))
    assert np.median(plane_err) < 3.0
    ball_err = np.rad2deg(np.arccos(np.clip(np.einsum("ij,ij->i", n[4000:], d), -1, 1)))
    assert np.median(ball_err) < 8.0


def test_residual_pass_finds_nothing_on_too_few_points():
    raw = np.random.default_rng(1).normal(size=(100, 3)) + np.array([0.0, 0.0, 2.0])
    label = np.full(100, -1, dtype=np.int32)
    assert residual_pass(raw, label, np.zeros(3), NO_ATT, seed=0, min_px=10) == []


@pytest.mark.parametrize(
    ("name", "part", "radius_m"), [("kitchen", "ball", 0.07), ("obstacle", "ball", 0.11)]
)
def test_generated_ball_is_found_only_with_the_residual_stages(name, part, radius_m):
    synth = synthetic.make_scene(name, n_views=1, seed=0)
    before = extract_organised(synth.scene, params=NO_ATT, grid=GRID_ONLY)
    assert not any(isinstance(p, Sphere) for p in before.primitives)
    ex = extract_organised(synth.scene, params=CLUTTER)
    balls = [p for p in ex.primitives if isinstance(p, Sphere)]
    assert balls
    ball = max(balls, key=lambda p: p.n_points)
    assert part_of(synth, ex, ball)[0] == part
    assert abs(ball.radius - radius_m) < 0.15 * radius_m
    valid = synth.scene.valid
    assert (ex.labels[valid] >= 0).mean() > (before.labels[valid] >= 0).mean() + 0.03


def test_generated_mug_is_a_cylinder_of_its_radius():
    synth = synthetic.make_scene("kitchen", n_views=1, seed=0)
    ex = extract_organised(synth.scene, params=CLUTTER)
    mugs = [
        p for p in ex.primitives if isinstance(p, Cylinder) and part_of(synth, ex, p)[0] == "mug"
    ]
    assert mugs and abs(mugs[0].radius - 0.04) < 0.005


def test_recorded_mosd_frame_matches_its_ground_truth_better():
    folder = SCENES / "mosd_learn33"
    if not folder.is_dir():
        pytest.skip(f"recorded scene mosd_learn33 not found in {SCENES}")
    from afford.geometry.io import load_scene
    from afford.geometry.segment.metrics import segmentation_scores

    scene = load_scene(folder)
    lab = np.asarray(scene.fields["label"]).astype(np.int64)
    parts = np.where((lab >= 1) & (lab <= 9), 0, lab)  # the table's parts pooled, as the bench
    parts[lab <= 0] = -1
    before = extract_organised(scene, params=NO_ATT, grid=GRID_ONLY)
    ex = extract_organised(scene, params=CLUTTER)
    s0, s1 = segmentation_scores(before.labels, parts), segmentation_scores(ex.labels, parts)
    assert s1.weighted_overlap >= s0.weighted_overlap + 0.02
    assert s1.objects_overlap >= s0.objects_overlap + 0.05
    assert (ex.labels >= 0).sum() >= 0.97 * scene.n_valid
