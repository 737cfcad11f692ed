"""Segmentation scores on hand-built label arrays."""

from __future__ import annotations

import numpy as np
import pytest
from afford.geometry.segment.metrics import mosd_objects, segmentation_scores


def test_mosd_label_encoding():
    lab = np.array([0, 1, 2, 9, 20, 21, 30, 151])
    assert mosd_objects(lab).tolist() == [-1, 0, 0, 0, 2, 2, 3, 15]


def test_perfect_segmentation():
    gt = np.array([0] * 6 + [2] * 3 + [3] * 1 + [-1] * 2)
    seg = np.array([5] * 6 + [1] * 3 + [0] * 1 + [7] * 2)  # ignored points may carry anything
    s = segmentation_scores(seg, gt)
    assert s.weighted_overlap == 1.0
    assert s.objects_overlap == 1.0
    assert s.over_segmentation == 0.0
    assert s.under_segmentation == 0.0
    assert s.n_points == 10
    assert s.n_segments == 3


def test_one_segment_for_everything():
    gt = np.array([0] * 6 + [2] * 3 + [3] * 1)
    s = segmentation_scores(np.zeros(10, dtype=int), gt)
    # the table's IoU is 6/10, each object's is its size / 10
    assert s.weighted_overlap == pytest.approx((6 * 0.6 + 3 * 0.3 + 1 * 0.1) / 10)
    assert s.objects_overlap == pytest.approx((3 * 0.3 + 1 * 0.1) / 4)
    assert s.under_segmentation == pytest.approx(0.4)
    assert s.over_segmentation == 0.0


def test_split_object_counts_as_over_segmentation():
    gt = np.array([0] * 6 + [2] * 4)
    seg = np.array([0] * 6 + [1, 1, 1, 2])
    s = segmentation_scores(seg, gt)
    assert s.over_segmentation == pytest.approx(0.1)
    assert s.under_segmentation == 0.0
    assert s.object_iou[2] == pytest.approx(0.75)
    # unsegmented points (-1) are lost: over-segmented, never an IoU of their own
    seg[-1] = -1
    s = segmentation_scores(seg, gt)
    assert s.over_segmentation == pytest.approx(0.1)
    assert s.n_segments == 2


def test_shape_mismatch():
    with pytest.raises(ValueError, match="segments"):
        segmentation_scores(np.zeros(3), np.zeros(4))
