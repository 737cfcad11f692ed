"""Algorithm 1 end to end: generated scenes with ground truth, and recorded scenes."""

import numpy as np
import pytest
from afford.geometry.decompose import ExtractParams, extract_primitives
from afford.geometry.recovery import primitive_recovery
from afford.geometry.scene import Scene

synthetic = pytest.importorskip("afford.geometry.synthetic")


@pytest.fixture(scope="module")
def obstacle(generated):
    return generated("obstacle", 0)


def _recovery(synth, ex):
    return primitive_recovery(
        ex.labels,
        [p.type for p in ex.primitives],
        synth.labels,
        [p.type for p in synth.primitives],
        gt_min_points=200,
    )


def test_labels_cover_every_input_point(obstacle):
    synth, ex = obstacle
    assert ex.labels.shape == (synth.scene.n_points,)
    assert ex.labels.dtype == np.int32
    assert (ex.labels[~synth.scene.valid] == -1).all()
    ids = np.unique(ex.labels[ex.labels >= 0])
    assert list(ids) == list(range(len(ex.primitives)))
    for p in ex.primitives:
        assert p.n_points == int((ex.labels == p.id).sum())


def test_obstacle_recovery_and_parameters(obstacle):
    synth, ex = obstacle
    rec = _recovery(synth, ex)
    # Measured 0.94-1.00 F1 with the defaults over seeds 0-3 (bench/recovery.py).
    assert rec.f1 >= 0.95  # seed 0: 1.00
    by_name = dict(zip(synth.parts, synth.primitives, strict=True))
    matched = {g: p for p, g, _ in rec.matches}
    for name in ("floor", "wall", "chair_seat", "box_top", "ball"):
        g = synth.parts.index(name)
        assert g in matched, f"{name} not recovered"
        fit, truth = ex.primitives[matched[g]], by_name[name]
        if truth.type == "plane":
            assert np.degrees(np.arccos(min(1.0, abs(np.dot(fit.normal, truth.normal))))) < 2.0
        else:
            assert abs(fit.radius - truth.radius) / truth.radius < 0.05


def test_recovery_over_all_generated_scenes(generated):
    """Mean primitive-recovery F1 over the four built-in scenes and the tuning seeds 0-1.

    The issue's target is 0.95. Measured 0.954 on seeds 0-1 (obstacle 1.00 / 1.00, tunnel
    1.00 / 0.94, staircase 1.00 / 0.93, kitchen 0.88 / 0.88) and 0.956 on the held-out
    seeds 2-3 (``python bench/recovery.py --seeds 2,3``). Extraction is deterministic per seed.
    """
    f1 = {(name, seed): _recovery(*generated(name, seed)).f1 for name in synthetic.SCENES
          for seed in (0, 1)}  # fmt: skip
    assert np.mean(list(f1.values())) >= 0.95, f1
    assert min(f1.values()) >= 0.85, f1  # the kitchen carcass front is the weakest part


def test_matched_parameters_over_all_generated_scenes(generated):
    """Issue 2's parameter targets on seeds 0-1: plane normals within 2°, radii within 5 %.

    Measured on the same extractions: 57/57 normals (worst 1.8°); 39/40 radii (26 cylinders
    of at most 3 cm: 25 within 5 %, the worst a chair leg at 3 m, +7.2 %).
    """
    normal_err, radius_err = [], []
    for name in synthetic.SCENES:
        for seed in (0, 1):
            synth, ex = generated(name, seed)
            for pid, g, _ in _recovery(synth, ex).matches:
                fit, truth = ex.primitives[pid], synth.primitives[g]
                if truth.type == "plane":
                    cos = min(1.0, abs(float(np.dot(fit.normal, truth.normal))))
                    normal_err.append(np.degrees(np.arccos(cos)))
                else:
                    radius_err.append((truth.radius, fit.radius / truth.radius - 1))
    normal_err = np.array(normal_err)
    radius_true, radius_rel = np.array(radius_err).T
    assert (normal_err < 2.0).all(), np.sort(normal_err)[-5:]
    assert np.mean(np.abs(radius_rel) < 0.05) >= 0.95, np.sort(np.abs(radius_rel))[-5:]
    thin = radius_true <= 0.03
    assert thin.sum() >= 20
    assert np.mean(np.abs(radius_rel[thin]) < 0.05) >= 0.9  # 16/26 before the thin refit
    assert np.abs(radius_rel[thin]).max() < 0.1  # -44 % before (a 2 cm post)


def test_bare_fused_cloud_recovers_nearly_what_the_rays_do(obstacle):
    """The same scene fused into one x y z cloud without sensor positions (as a SLAM system
    writes it): thresholds scale with the noise read from the data (``noise_from_data``).

    Measured on seed 0: F1 0.938 bare against 1.000 with rays (the fixed 1.5 m fallback gave
    0.522); over the scenes and seeds of ``bench/recovery.py --bare`` the gap is larger on some.
    """
    synth, ex = obstacle
    bare = synthetic.make_scene("obstacle", n_views=3, seed=0, bare=True)
    ex_bare = extract_primitives(bare.scene, seed=0)
    assert "noise" in ex_bare.timings_s
    f1_rays, f1_bare = _recovery(synth, ex).f1, _recovery(bare, ex_bare).f1
    assert f1_bare >= f1_rays - 0.07, (f1_bare, f1_rays)
    matched = {g for _, g, _ in _recovery(bare, ex_bare).matches}
    for name in ("floor", "wall", "chair_seat", "box_top", "pipe"):
        assert bare.parts.index(name) in matched, f"{name} not recovered from the bare cloud"


def test_floor_faces_up_and_is_at_height_zero(obstacle):
    synth, ex = obstacle
    floor = max(ex.primitives, key=lambda p: p.n_points)
    assert floor.type == "plane"
    assert np.dot(floor.normal, synth.scene.up) > 0.999
    assert abs(floor.height) < 0.02
    assert floor.area > 5.0


# One view is one organised frame: the default path (auto) takes the grid path on it, so the
# tests on such frames below run both that and the points path they were written for.
PATHS = ["points", "auto"]


@pytest.mark.parametrize("path", PATHS)
def test_deterministic_for_a_seed(path):
    synth = synthetic.make_scene("kitchen", n_views=1, width=320, height=240, seed=1)
    params = ExtractParams(path=path)
    a = extract_primitives(synth.scene, seed=7, params=params)
    b = extract_primitives(synth.scene, seed=7, params=params)
    assert np.array_equal(a.labels, b.labels)
    assert [p.model_dump() for p in a.primitives] == [p.model_dump() for p in b.primitives]


def test_too_few_points_is_a_clear_error():
    pts = np.random.default_rng(0).normal(size=(10, 3))
    scene = Scene(points=pts, valid=np.ones(10, bool), up=np.array([0, 0, 1.0]), up_source="given")
    with pytest.raises(ValueError, match="10 valid points"):
        extract_primitives(scene)


def test_bad_params_are_rejected():
    with pytest.raises(ValueError, match="sensor"):
        ExtractParams(sensor="sonar")
    with pytest.raises(ValueError, match="tau_min"):
        ExtractParams(tau_min=500, tau_max=100)


# ---- recorded scenes (skipped when ../shared/scenes is absent) ----


_PIPE_RADII: dict[str, float] = {}


def _pipe_radius(scene_path, scene_id: str) -> float:
    """The radius of the largest cylinder extracted from a pipe scene (once per scene)."""
    from afford.geometry.io import load_scene

    folder = scene_path(scene_id)  # skips when the scene is absent
    if scene_id not in _PIPE_RADII:
        ex = extract_primitives(load_scene(folder), params=ExtractParams(sensor="realsense"))
        cylinders = [p for p in ex.primitives if p.type == "cylinder"]
        _PIPE_RADII[scene_id] = max(cylinders, key=lambda p: p.n_points).radius
    return _PIPE_RADII[scene_id]


def test_sewer_pipe_340mm_radius_matches_the_recording_authors_fit(scene_path):
    # Reference: the authors' own cylinder fit of this recording (Schnabel RANSAC, their
    # cloud2021-12-14-14-53.ply-cylinders.txt: r = 0.176843 m), which a full-wall robust circle
    # fit repeats (0.1771 m) and which 4 recordings of the rig repeat (0.1767-0.1770 m). The
    # nominal 0.17 m is 4.0 % below what the recording measures: docs/performance.md.
    assert abs(_pipe_radius(scene_path, "sewer_pipe_340mm_1453") - 0.176843) / 0.176843 < 0.03


def test_sewer_pipe_180mm_radius_within_the_nominal(scene_path):
    # The recorded cross-section is oval (semi-axes 89.9 and 83.4 mm, a full-wall circle fit
    # 0.0854 m, the authors' fit 0.0831 m); the range-scaled inlier thresholds (about 3 mm at
    # 0.25 m) keep only the far-wall arc (0.0935 m), which the full-wall refit
    # (afford.geometry.fit.full_wall) widens to the whole wall.
    r = _pipe_radius(scene_path, "sewer_pipe_180mm")
    assert abs(r - 0.09) / 0.09 < 0.06


def test_sewer_pipe_180mm_radius_matches_the_full_wall(scene_path):
    assert abs(_pipe_radius(scene_path, "sewer_pipe_180mm") - 0.0854) / 0.0854 < 0.03


@pytest.mark.parametrize("path", PATHS)
@pytest.mark.parametrize("scene_id", ["pcl_office1", "pcl_table_scene_mug"])
def test_support_plane_faces_up(scene_path, scene_id, path):
    from afford.geometry.io import load_scene

    scene = load_scene(scene_path(scene_id))
    ex = extract_primitives(scene, params=ExtractParams(path=path))
    planes = [p for p in ex.primitives if p.type == "plane" and p.n_points > 5000]
    angles = [np.degrees(np.arccos(min(1.0, np.dot(p.normal, scene.up)))) for p in planes]
    assert min(angles) < 5.0


@pytest.mark.parametrize("path", PATHS)
def test_table_scene_mug_is_a_cylinder(scene_path, path):
    from afford.geometry.io import load_scene

    scene = load_scene(scene_path("pcl_table_scene_mug"))
    ex = extract_primitives(scene, params=ExtractParams(path=path))
    mugs = [p for p in ex.primitives if p.type == "cylinder" and p.n_points > 2000]
    assert mugs, "no mug-sized cylinder"
    mug = max(mugs, key=lambda p: p.n_points)
    assert 0.035 < mug.radius < 0.05  # manifest: r ~ 4 cm
    assert abs(np.dot(mug.axis, scene.up)) > np.cos(np.radians(15))  # standing on the table
    # the contact analysis on recorded data: the mug rests on the table top, so it can move
    table = max((p for p in ex.primitives if p.type == "plane"), key=lambda p: p.n_points)
    assert mug.free_standing, mug.attachment
    assert mug.attachment.startswith("stands on") and f"#{table.id}" in mug.attachment


def test_world_frame_cloud_without_sensor_faces_the_free_side(tmp_path):
    """A z-up cloud with no sensor information: normals point to the free side anyway."""
    from afford.geometry.io import load_scene

    rng = np.random.default_rng(0)
    floor = np.c_[rng.uniform(-2, 2, (20000, 2)), rng.normal(0, 0.002, 20000)]
    table = np.c_[rng.uniform(0, 1, (5000, 2)), 0.75 + rng.normal(0, 0.002, 5000)]
    wall = np.c_[
        rng.uniform(-2, 2, 10000), 2 + rng.normal(0, 0.002, 10000), rng.uniform(0, 2.5, 10000)
    ]
    np.save(tmp_path / "room.npy", np.r_[floor, table, wall])
    scene = load_scene(tmp_path / "room.npy", up=(0, 0, 1))
    assert not scene.camera_origins_known
    ex = extract_primitives(scene)
    planes = sorted((p for p in ex.primitives if p.type == "plane"), key=lambda p: -p.n_points)
    floor_p, wall_p, table_p = planes[:3]
    assert floor_p.normal[2] > 0.99 and table_p.normal[2] > 0.99  # both face up
    assert wall_p.normal[1] < -0.99  # faces into the room
    assert abs(table_p.height - 0.75) < 0.01
    assert np.isnan(table_p.camera_distance)
