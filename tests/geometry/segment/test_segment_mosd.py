"""LCCP with the library defaults on the four real mOSD table-top scenes (skipped when absent).

Measured with these defaults (bench/segment_mosd.py): mean weighted overlap 0.935, objects-only
0.922 (tune scenes learn0/learn33: 0.984/0.948; held-out test24/test55: 0.886/0.897);
Euclidean 2 cm: 0.617/0.149. PCL's LCCP example defaults reach 0.753. The bounds below leave a
margin of ~0.03 for library-version noise.
"""

from __future__ import annotations

import numpy as np
import pytest
from afford.geometry.io import load_scene
from afford.geometry.segment import euclidean_segments, lccp
from afford.geometry.segment.metrics import mosd_objects, segmentation_scores

pytestmark = pytest.mark.scenes

SCENES = ("mosd_learn0", "mosd_learn33", "mosd_test24", "mosd_test55")


@pytest.fixture(scope="module")
def mosd(scene_path):
    out = {}
    for sid in SCENES:
        scene = load_scene(scene_path(sid))
        out[sid] = (scene, mosd_objects(scene.fields["label"]))
    return out


@pytest.fixture(scope="module")
def lccp_scores(mosd):
    res = {}
    for sid, (scene, objects) in mosd.items():
        labels = lccp(scene.points, camera_origins=scene.camera_origins)
        assert (labels[~scene.valid] == -1).all()
        assert (labels[scene.valid] >= 0).all()
        res[sid] = segmentation_scores(labels, objects)
    return res


def test_lccp_reaches_the_targets(lccp_scores):
    wov = np.mean([s.weighted_overlap for s in lccp_scores.values()])
    obj = np.mean([s.objects_overlap for s in lccp_scores.values()])
    assert wov >= 0.90  # measured 0.935; PCL example defaults 0.753
    assert obj >= 0.89  # measured 0.922
    held = [lccp_scores[s] for s in ("mosd_test24", "mosd_test55")]
    assert np.mean([s.weighted_overlap for s in held]) >= 0.85  # measured 0.886
    assert np.mean([s.objects_overlap for s in held]) >= 0.86  # measured 0.897


def test_lccp_leaks_little_into_the_table(lccp_scores):
    for sid, s in lccp_scores.items():
        assert s.under_segmentation < 0.03, sid  # measured <= 0.0095


def test_lccp_beats_euclidean_baseline(mosd, lccp_scores):
    scene, objects = mosd["mosd_learn33"]
    eu = segmentation_scores(euclidean_segments(scene.points, tolerance_m=0.02), objects)
    assert eu.objects_overlap < 0.3  # objects sit on the table: one cluster
    assert lccp_scores["mosd_learn33"].objects_overlap > eu.objects_overlap + 0.5
