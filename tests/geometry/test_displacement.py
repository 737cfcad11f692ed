"""Strategy 3's measurement: a primitive's displacement between a before and an after scan."""

from __future__ import annotations

import glob

import numpy as np
import pytest
from afford.geometry.displacement import (
    DisplacementInputError,
    primitive_displacement,
    primitive_points,
)
from afford.validation import decide_displacement

STRATEGY_3 = {
    "strategy": "3",
    "measure": "displacement",
    "op": ">=",
    "threshold": 0.02,
    "unit": "m",
    "direction": None,
}


def _board_scene(seed=0):
    """A 30 x 30 cm board facing +x at x = 1 m above a floor; (points, board indices)."""
    rng = np.random.default_rng(seed)
    yz = rng.uniform(-0.15, 0.15, size=(900, 2))
    board = np.column_stack([np.full(900, 1.0), yz[:, 0], 0.5 + yz[:, 1]])
    floor = np.column_stack([rng.uniform(0.3, 2.0, 6000), rng.uniform(-1, 1, 6000), np.zeros(6000)])
    pts = np.vstack([board, floor]) + rng.normal(0, 0.001, (6900, 3))
    return pts, np.arange(900)


@pytest.mark.parametrize("delta", [0.0, 0.01, 0.05, 0.12])
def test_moved_board_in_one_frame(delta):
    before, idx = _board_scene()
    after = before.copy()
    after[idx] += delta * np.array([-1.0, 0.0, 0.0])
    m = primitive_displacement(before, idx, after, direction=(-1, 0, 0))
    assert m.problem is None and m.registration == "given"
    assert m.displacement_m == pytest.approx(delta, abs=0.002)
    assert m.fitness > 0.9


def test_after_scan_in_another_frame_with_a_known_pose():
    before, idx = _board_scene()
    after = before.copy()
    after[idx] += (-0.05, 0.0, 0.0)
    c, s = np.cos(0.4), np.sin(0.4)
    T = np.array(
        [[c, -s, 0, 0.3], [s, c, 0, -0.2], [0, 0, 1, 0.05], [0, 0, 0, 1.0]]
    )  # before<-after
    after_own = (after - T[:3, 3]) @ T[:3, :3]  # the after scan in its own frame
    m = primitive_displacement(before, idx, after_own, direction=(-1, 0, 0), T_before_after=T)
    assert m.displacement_m == pytest.approx(0.05, abs=0.002)


def test_a_primitive_that_left_the_view_is_not_found():
    before, idx = _board_scene()
    after = np.delete(before, idx, axis=0)
    m = primitive_displacement(before, idx, after)
    assert m.problem is not None and "not found" in m.problem
    assert decide_displacement(m, STRATEGY_3).decision == "inconclusive"


def test_bad_input():
    before, idx = _board_scene()
    with pytest.raises(DisplacementInputError, match="need >= 20"):
        primitive_displacement(before, idx[:5], before)
    with pytest.raises(DisplacementInputError, match="indices outside"):
        primitive_displacement(before, [10**6], before)


def test_primitive_points_select_the_board_from_its_json():
    before, idx = _board_scene()
    board = {
        "type": "plane",
        "params": {
            "normal": [1, 0, 0],
            "centroid": [1.0, 0.0, 0.5],
            "axes": [[0, 1, 0], [0, 0, 1]],
            "extent": [0.3, 0.3],
        },
    }
    sel = primitive_points(before, board, threshold_m=0.01)
    assert set(idx) <= set(sel) and len(sel) < len(idx) + 60  # plus a few floor points


# ---- recorded scenes --------------------------------------------------------------------


@pytest.fixture(scope="module")
def milk(scene_path):
    from afford.extract import run_extract

    r = run_extract(scene_path("pcl_milk_cartoon_clorox"))
    return r.scene.points, r.extraction


@pytest.mark.scenes
@pytest.mark.slow
@pytest.mark.parametrize("delta", [0.0, 0.01, 0.05])
def test_recorded_scene_with_one_object_moved(milk, delta):
    points, ex = milk
    bottle = max(
        (p for p in ex.primitives if p.type == "cylinder" and p.free_standing),
        key=lambda p: p.n_points,
    )
    idx = np.flatnonzero(ex.labels == bottle.id)
    floor_n = np.asarray(max(ex.primitives, key=lambda p: p.n_points).normal)
    push = np.cross(floor_n, [1.0, 0.0, 0.0])
    push /= np.linalg.norm(push)  # horizontal
    after = points.copy()
    after[idx] += delta * push
    m = primitive_displacement(points, idx, after, direction=push)
    assert m.displacement_m == pytest.approx(delta, abs=0.002)
    ev = decide_displacement(m, STRATEGY_3)
    assert ev.decision == ("validated" if delta >= 0.02 else "refuted")


@pytest.fixture(scope="module")
def grabber(scene_path):
    from afford.extract import run_extract
    from afford.geometry.io import load_scene

    frames = sorted(glob.glob(str(scene_path("pcl_grabber_sequence") / "pcd" / "*.pcd")))
    r = run_extract(frames[0])
    return r.scene.points, r.extraction, load_scene(frames[1]).points


@pytest.mark.scenes
@pytest.mark.slow
def test_real_second_capture_of_a_static_scene(grabber):
    # 0.25 s later the camera has shifted 1-5 cm, the objects have not: after registration
    # no free-standing primitive moved, so strategy 3 refutes a push that did not happen
    before, ex, after = grabber
    box = max((p for p in ex.primitives if p.free_standing), key=lambda p: p.n_points)
    idx = np.flatnonzero(ex.labels == box.id)
    m = primitive_displacement(before, idx, after, register=True)
    assert m.registration == "global" and m.registration_fitness > 0.8
    assert m.problem is None and m.displacement_m < 0.008
    assert decide_displacement(m, STRATEGY_3).decision == "refuted"
    # the same real capture with that object's points pushed 6 cm
    n = np.asarray(box.normal) if box.type == "plane" else np.array([1.0, 0.0, 0.0])
    moved = after.copy()
    moved[idx] -= 0.06 * n  # the organised frames share pixels: nearly the same points
    m = primitive_displacement(before, idx, moved, direction=-n, register=True)
    assert m.displacement_m == pytest.approx(0.06, abs=0.008)
    assert decide_displacement(m, STRATEGY_3).decision == "validated"
