"""Generated scenes: determinism, ground truth, sensor model, visibility of every part."""

from __future__ import annotations

import numpy as np
import pytest
from afford.geometry.primitives import Cylinder, Plane, Sphere
from afford.geometry.synthetic import (
    KINECT,
    NOISELESS,
    SCENES,
    SyntheticSceneError,
    make_scene,
)

VOXEL_M = 0.01


def distance_to(prim, points):
    """Unsigned distance of (K, 3) points to a ground-truth primitive's surface."""
    if isinstance(prim, Plane):
        return np.abs(points @ np.array(prim.normal) + prim.offset)
    if isinstance(prim, Cylinder):
        a = np.array(prim.axis)
        q = points - np.array(prim.center)
        radial = np.linalg.norm(q - np.outer(q @ a, a), axis=1)
        return np.abs(radial - prim.radius)
    assert isinstance(prim, Sphere)
    return np.abs(np.linalg.norm(points - np.array(prim.center), axis=1) - prim.radius)


def n_voxels(points, voxel_m=VOXEL_M):
    """Number of occupied voxels (1-D keys: much faster than np.unique(axis=0))."""
    k = np.floor(points / voxel_m).astype(np.int64) + (1 << 20)
    return np.unique((k[:, 0] << 42) | (k[:, 1] << 21) | k[:, 2]).size


def per_point_depth_and_origin(synth):
    z = np.concatenate([f.depth_m.ravel().astype(np.float64) for f in synth.frames])
    view = synth.scene.fields["view"]
    origins = synth.scene.camera_origins[view]
    return z, origins


@pytest.fixture(scope="module", params=SCENES)
def full(request):
    """Each scene at the default size (3 views, 640 x 480, seed 0)."""
    return make_scene(request.param)


def test_scene_names():
    assert SCENES == ("obstacle", "tunnel", "staircase", "kitchen")


def test_expected_parts_exist():
    names = {n: set(make_scene(n, n_views=1, width=16, height=12).parts) for n in SCENES}
    assert {
        "floor",
        "wall",
        "chair_seat",
        "chair_back",
        "box_top",
        "box_front",
        "pipe",
        "ball",
    } <= names["obstacle"]
    assert {f"chair_leg_{i}" for i in range(4)} <= names["obstacle"]
    assert {"floor", "tunnel_wall", "pipe_0", "pipe_1", "handrail"} <= names["tunnel"]
    assert {"tread_2", "riser_0", "wall", "handrail"} <= names["staircase"]
    assert {"counter_top", "door_0", "handle_0", "handle_1", "mug", "ball", "wall"} <= names[
        "kitchen"
    ]


def test_deterministic_for_a_seed():
    a = make_scene("obstacle", n_views=2, width=160, height=120, seed=7)
    b = make_scene("obstacle", n_views=2, width=160, height=120, seed=7)
    c = make_scene("obstacle", n_views=2, width=160, height=120, seed=8)
    assert np.array_equal(a.scene.points, b.scene.points, equal_nan=True)
    assert np.array_equal(a.labels, b.labels)
    assert a.primitives == b.primitives
    assert not np.array_equal(a.scene.points, c.scene.points, equal_nan=True)
    # the seed changes the noise, never the camera poses
    for fa, fc in zip(a.frames, c.frames, strict=True):
        assert np.array_equal(fa.T_world_camera, fc.T_world_camera)


def test_scene_record_is_consistent(full):
    s = full
    n = s.scene.n_points
    assert n == 3 * 640 * 480
    assert s.labels.shape == (n,) and s.labels.dtype == np.int32
    assert s.scene.valid.shape == (n,)
    assert np.isnan(s.scene.points[~s.scene.valid]).all()
    assert np.isfinite(s.scene.points[s.scene.valid]).all()
    assert (s.labels[~s.scene.valid] == -1).all()
    assert s.labels.max() < len(s.parts)
    assert len(s.parts) == len(s.primitives) == len(set(s.parts))
    assert tuple(s.scene.up) == (0.0, 0.0, 1.0) and s.scene.up_source == "given"
    assert s.scene.source["format"] == "synthetic" and s.scene.source["name"] == s.name
    assert s.scene.source["n_views"] == 3 and s.scene.camera_origins.shape == (3, 3)
    counts = np.bincount(s.labels[s.labels >= 0], minlength=len(s.parts))
    for i, prim in enumerate(s.primitives):
        assert prim.id == i and prim.n_points == counts[i]
        assert prim.rms == 0.0 and prim.seed == 0


def test_invalid_and_flying_fractions_are_sane(full):
    s = full
    invalid = 1.0 - s.scene.n_valid / s.scene.n_points
    assert 0.03 < invalid < 0.5, invalid
    flying = np.count_nonzero(s.scene.valid & (s.labels < 0)) / s.scene.n_valid
    assert 0.0 < flying < 0.02, flying


def test_valid_depths_in_range_and_quantised(full):
    fb = KINECT.focal_px * KINECT.baseline_m
    for frame in full.frames:
        z = frame.depth_m[np.isfinite(frame.depth_m)].astype(np.float64)
        assert z.min() >= 0.4 and z.max() <= 4.0
        steps = fb / z * KINECT.subpixel  # disparity in 1/8 px: whole numbers
        assert np.abs(steps - np.round(steps)).max() < 2e-3
        # far fewer distinct depths than pixels: the levels are z^2/315 m apart
        assert np.unique(z).size < 0.01 * z.size


def test_points_lie_on_their_primitive_within_the_noise(full):
    """Median |distance| within 2 sigma at the point's depth (along the ray, with quantisation)."""
    s = full
    z, origins = per_point_depth_and_origin(s)
    ray = s.scene.points - origins
    ray_len = np.linalg.norm(ray, axis=1) / z
    sigma = np.sqrt(KINECT.axial_sigma_m(z) ** 2 + KINECT.depth_step_m(z) ** 2 / 12.0) * ray_len
    for i, prim in enumerate(s.primitives):
        idx = np.flatnonzero(s.labels == i)
        if idx.size < 100:
            continue
        dist = distance_to(prim, s.scene.points[idx])
        if isinstance(prim, Plane):  # an error along the ray shows as |cos| of it off the plane
            r = ray[idx]
            cos = np.abs(r @ np.array(prim.normal)) / np.linalg.norm(r, axis=1)
            ratio = dist / (sigma[idx] * cos)
        else:
            ratio = dist / sigma[idx]
        med = float(np.median(ratio))
        assert med < 2.0, (s.parts[i], med)
        if isinstance(prim, Plane) and idx.size > 500:
            assert med > 0.3, (s.parts[i], med)  # the noise is really there (0.67 for a Gaussian)


def test_noiseless_points_are_exactly_on_their_primitive():
    for name in SCENES:
        s = make_scene(name, n_views=2, width=160, height=120, noise=NOISELESS)
        assert not (s.scene.valid & (s.labels < 0)).any()
        for i, prim in enumerate(s.primitives):
            pts = s.scene.points[s.labels == i]
            if len(pts):
                assert distance_to(prim, pts).max() < 1e-9, (name, s.parts[i])


def test_no_return_beyond_grazing_incidence(full):
    s = full
    view = s.scene.fields["view"]
    for i, prim in enumerate(s.primitives):
        if not isinstance(prim, Plane):
            continue
        idx = np.flatnonzero(s.labels == i)
        ray = s.scene.points[idx] - s.scene.camera_origins[view[idx]]
        cos = np.abs(ray @ np.array(prim.normal)) / np.linalg.norm(ray, axis=1)
        assert (cos > np.cos(np.radians(85.5))).all(), s.parts[i]


def test_plane_normals_face_the_cameras_that_see_them(full):
    s = full
    view = s.scene.fields["view"]
    for i, prim in enumerate(s.primitives):
        if isinstance(prim, Plane) and prim.n_points:
            cams = s.scene.camera_origins[np.unique(view[s.labels == i])]
            assert (cams @ np.array(prim.normal) + prim.offset > 0).all(), s.parts[i]


def test_every_part_is_seen(full):
    """>= 200 occupied 1 cm voxels in one view; thin parts >= 100 over all views."""
    s = full
    view = s.scene.fields["view"]
    for i, name in enumerate(s.parts):
        m = s.labels == i
        vox = [n_voxels(s.scene.points[m & (view == v)]) for v in range(s.n_views)]
        if name in s.thin:
            assert n_voxels(s.scene.points[m]) >= 100, (name, vox)
        else:
            assert max(vox) >= 200, (name, vox)


def test_frames_reproject_to_the_cloud(full):
    s = full
    k = s.intrinsics
    h, w = s.frames[0].depth_m.shape
    v, u = np.mgrid[0:h, 0:w]
    for i, f in enumerate(s.frames):
        z = f.depth_m.astype(np.float64)
        p_cam = np.stack([(u - k[0, 2]) / k[0, 0] * z, (v - k[1, 2]) / k[1, 1] * z, z], -1)
        p_world = p_cam.reshape(-1, 3) @ f.T_world_camera[:3, :3].T + f.T_world_camera[:3, 3]
        block = s.scene.points[i * h * w : (i + 1) * h * w]
        assert np.allclose(p_world, block, atol=1e-5, equal_nan=True)
        assert np.array_equal(f.labels.ravel(), s.labels[i * h * w : (i + 1) * h * w])
        assert np.allclose(np.linalg.det(f.T_world_camera[:3, :3]), 1.0)


def test_camera_poses_are_kinect_like(full):
    for f in full.frames:
        t = f.T_world_camera
        assert 1.0 <= t[2, 3] <= 1.6  # height
        assert t[2, 2] < 0.0  # optical axis slightly downward
        assert abs(t[2, 0]) < 1e-12  # no roll: x axis horizontal


def test_box_faces_have_their_true_area():
    s = make_scene("obstacle", n_views=1, width=32, height=24)
    by_name = dict(zip(s.parts, s.primitives, strict=True))
    assert by_name["box_front"].area == pytest.approx(0.5 * 0.4)
    assert by_name["box_front"].extent == pytest.approx((0.5, 0.4))
    assert by_name["box_top"].area == pytest.approx(0.5 * 0.4)
    assert by_name["box_left"].area == pytest.approx(0.4 * 0.4)
    assert by_name["box_top"].height == pytest.approx(0.4)
    assert by_name["box_top"].normal == pytest.approx((0, 0, 1))
    assert by_name["floor"].area == pytest.approx(16.0)
    assert by_name["chair_leg_0"].radius == pytest.approx(0.015)
    assert by_name["chair_leg_0"].axis == pytest.approx((0, 0, 1))
    assert 0.04 <= by_name["pipe"].radius <= 0.05
    assert by_name["pipe"].height == pytest.approx(1.0)
    assert by_name["ball"].height == pytest.approx(by_name["ball"].radius)
    # the stepped side of the stair is a union of rectangles: 5 steps of 17 cm
    st = make_scene("staircase", n_views=1, width=32, height=24)
    side = st.primitives[st.part_index("stair_side")]
    assert side.extent == pytest.approx((1.92, 0.85))
    assert side.area == pytest.approx(0.17 * sum(1.92 - i * 0.28 for i in range(5)))


def test_cylinder_axes_are_canonical():
    for name in SCENES:
        for prim in make_scene(name, n_views=1, width=16, height=12).primitives:
            if isinstance(prim, Cylinder):
                a = np.array(prim.axis)
                assert np.isclose(np.linalg.norm(a), 1.0) and a[2] >= 0.0


@pytest.mark.parametrize(
    ("kwargs", "needle"),
    [
        ({"name": "garden"}, "obstacle, tunnel"),
        ({"name": "obstacle", "n_views": 0}, "n_views"),
        ({"name": "obstacle", "width": 4}, "width"),
        ({"name": "obstacle", "seed": -1}, "seed"),
        ({"name": "obstacle", "n_views": 2.5}, "n_views"),
        ({"name": "obstacle", "noise": "kinect"}, "noise"),
    ],
)
def test_bad_arguments_raise_named_errors(kwargs, needle):
    name = kwargs.pop("name")
    with pytest.raises(SyntheticSceneError, match=needle):
        make_scene(name, **kwargs)


def test_part_lookup():
    s = make_scene("kitchen", n_views=1, width=64, height=48)
    assert s.parts[s.part_index("mug")] == "mug"
    assert s.part_mask("mug").sum() == s.primitives[s.part_index("mug")].n_points
    with pytest.raises(SyntheticSceneError, match="no part 'sink'"):
        s.part_index("sink")


def test_pixel_window_culling_changes_nothing(monkeypatch):
    """Testing each piece only inside its projected bounding box gives the full-image result."""
    from afford.geometry.synthetic import _generate

    culled = [make_scene(n, n_views=2, width=160, height=120) for n in SCENES]
    monkeypatch.setattr(_generate, "_window", lambda piece, pose, k, w, h: (0, h, 0, w))
    for a in culled:
        b = make_scene(a.name, n_views=2, width=160, height=120)
        assert np.array_equal(a.labels, b.labels), a.name
        assert np.array_equal(a.scene.points, b.scene.points, equal_nan=True), a.name
