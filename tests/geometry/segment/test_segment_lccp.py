"""LCCP on a synthetic table-top frame, the convexity criterion, and input handling."""

from __future__ import annotations

import numpy as np
import pytest
from _segment_synth import BOX_A, BOX_B, CYL, TABLE
from afford.geometry.segment import (
    SegmentInputError,
    convex_edges,
    euclidean_segments,
    lccp,
)
from afford.geometry.segment.metrics import segmentation_scores


@pytest.fixture(scope="module")
def segmented(table_scene):
    pts, _, cam = table_scene
    return lccp(pts, camera_origins=cam[None])


def test_lccp_separates_objects_from_table(table_scene, segmented):
    _, gt, _ = table_scene
    scores = segmentation_scores(segmented, gt, table=TABLE)
    assert scores.objects_overlap >= 0.9
    assert scores.weighted_overlap >= 0.95
    for obj in (TABLE, BOX_A, BOX_B, CYL):
        assert scores.object_iou[obj] >= 0.85, (obj, scores.object_iou)
    assert scores.under_segmentation < 0.01


def test_euclidean_baseline_merges_objects_with_table(table_scene):
    # the scene is not trivially separable: objects touch the table
    pts, gt, _ = table_scene
    scores = segmentation_scores(euclidean_segments(pts, tolerance_m=0.02), gt, table=TABLE)
    assert scores.objects_overlap < 0.5


def test_invalid_points_keep_their_place(table_scene, segmented):
    pts, _, _ = table_scene
    valid = np.isfinite(pts).all(axis=1)
    assert segmented.shape == (len(pts),)
    assert segmented.dtype == np.int32
    assert (segmented[~valid] == -1).all()
    assert (segmented[valid] >= 0).all()
    # the same cloud without its NaN rows gives the same labels on the valid rows
    assert np.array_equal(lccp(pts[valid], camera_origins=_cam(table_scene)), segmented[valid])


def _cam(table_scene):
    return table_scene[2][None]


def test_deterministic(table_scene, segmented):
    pts, _, _ = table_scene
    assert np.array_equal(lccp(pts, camera_origins=_cam(table_scene)), segmented)


def test_far_from_origin_and_float32(table_scene, segmented):
    pts, gt, cam = table_scene
    shift = np.array([1000.0, -2000.0, 500.0])
    far = lccp(pts + shift, camera_origins=(cam + shift)[None])
    a = segmentation_scores(far, gt).weighted_overlap
    b = segmentation_scores(segmented, gt).weighted_overlap
    assert a == pytest.approx(b, abs=0.01)
    f32 = lccp(pts.astype(np.float32), camera_origins=cam[None])
    assert segmentation_scores(f32, gt).objects_overlap >= 0.9


def test_labels_ordered_by_size(segmented):
    counts = np.bincount(segmented[segmented >= 0])
    assert (np.diff(counts) <= 0).all()


@pytest.mark.parametrize(
    ("kwargs", "field"),
    [
        ({"points": np.zeros((10, 2))}, "points"),
        ({"points": np.full((10, 3), np.nan)}, "points"),
        ({"points": np.zeros((10, 3)), "voxel_m": 0.0}, "voxel_m"),
        ({"points": np.zeros((10, 3)), "seed_m": -1.0}, "seed_m"),
        ({"points": np.zeros((10, 3)), "normals": np.zeros((9, 3))}, "normals"),
        ({"points": np.zeros((10, 3)), "camera_origins": [[np.nan, 0, 0]]}, "camera_origins"),
        ({"points": np.zeros((10, 3)), "k_convexity": -1}, "k_convexity"),
    ],
)
def test_bad_input_names_the_argument(kwargs, field):
    with pytest.raises(SegmentInputError, match=field):
        lccp(**kwargs)


def _two_planes(angle_deg: float, convex: bool):
    """Centroids/normals of two patches meeting at an edge along y, dihedral opening ``angle``."""
    half = np.radians(angle_deg) / 2
    # patch centres 5 cm either side of the edge line, tilted down (ridge) or up (valley)
    sign = -1.0 if convex else 1.0
    x1 = np.array([-0.05 * np.cos(half), 0.0, sign * 0.05 * np.sin(half)])
    x2 = np.array([0.05 * np.cos(half), 0.0, sign * 0.05 * np.sin(half)])
    n1 = np.array([-np.sin(half) * -sign, 0.0, np.cos(half)])
    n2 = np.array([np.sin(half) * -sign, 0.0, np.cos(half)])
    return np.stack([x1, x2]), np.stack([n1, n2])


def test_convexity_criterion():
    c, n = _two_planes(60, convex=True)
    assert convex_edges(c, n, [[0, 1]]).tolist() == [True]
    c, n = _two_planes(60, convex=False)
    assert convex_edges(c, n, [[0, 1]]).tolist() == [False]
    # a shallow valley within the concavity tolerance counts as convex (noise on planes)
    c, n = _two_planes(6, convex=False)
    assert convex_edges(c, n, [[0, 1]], concavity_tolerance_deg=10).tolist() == [True]
    assert convex_edges(c, n, [[0, 1]], concavity_tolerance_deg=4).tolist() == [False]


def test_sanity_criterion_rejects_singular_configuration():
    # patches side by side along their intersection line: d parallel to n1 x n2
    c = np.array([[0.0, -0.05, 0.0], [0.0, 0.05, 0.0]])
    n = np.array([[-np.sin(0.5), 0.0, np.cos(0.5)], [np.sin(0.5), 0.0, np.cos(0.5)]])
    assert convex_edges(c, n, [[0, 1]], use_sanity=False).tolist() == [True]
    assert convex_edges(c, n, [[0, 1]], use_sanity=True).tolist() == [False]


def test_k_convexity_needs_common_convex_neighbours():
    # a triangle of coplanar patches plus a pendant patch: only the pendant edge has no
    # common neighbour
    c = np.array([[0, 0, 0], [0.05, 0, 0], [0.025, 0.04, 0], [0.1, 0, 0]], dtype=float)
    n = np.tile([0.0, 0.0, 1.0], (4, 1))
    e = [[0, 1], [1, 2], [0, 2], [1, 3]]
    assert convex_edges(c, n, e, k_convexity=0).tolist() == [True] * 4
    assert convex_edges(c, n, e, k_convexity=1).tolist() == [True, True, True, False]


def test_docstring_examples():
    import doctest

    from afford.geometry.segment import _lccp

    assert doctest.testmod(_lccp).failed == 0


@pytest.mark.parametrize(
    "kwargs",
    [
        {"k_convexity": 1, "use_sanity": False},
        {"smoothness_threshold": None, "patch_normals": "mean", "n_iterations": 3},
        {"min_segment_points": 500},
        {"color_importance": 1.0},
    ],
)
def test_options_keep_objects_apart(table_scene, kwargs):
    pts, gt, cam = table_scene
    colors = np.where((gt == TABLE)[:, None], [200, 180, 150], [30, 60, 200])
    cams = np.stack([cam, cam + np.array([0.3, 0.0, 0.0])])  # two sensor positions
    labels = lccp(pts, colors=colors, camera_origins=cams, **kwargs)
    scores = segmentation_scores(labels, gt)
    assert scores.objects_overlap >= 0.9, scores.object_iou
    if "min_segment_points" in kwargs:
        counts = np.bincount(labels[labels >= 0])
        assert counts.min() >= 500
