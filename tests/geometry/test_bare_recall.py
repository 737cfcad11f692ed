"""Bare fused clouds as users hand them over (x y z float32, no sensor positions): the three
kinds of failure issue 14 measured on the generated scenes (3 views, the tuning seeds), each on
the scene and seed where it showed. Each fails on the branch point c430ed5."""

import dataclasses

import numpy as np
import pytest
from afford.geometry import synthetic
from afford.geometry.decompose import extract_primitives
from afford.geometry.recovery import label_iou


def _bare_float32(name: str, seed: int):
    bare = synthetic.make_scene(name, n_views=3, seed=seed, bare=True)
    as_ply = bare.scene.points.astype(np.float32).astype(np.float64)
    ex = extract_primitives(dataclasses.replace(bare.scene, points=as_ply), seed=seed)
    return bare, ex, label_iou(ex.labels, bare.labels)


def _found_as(bare, ex, iou, part: str, shape: str) -> bool:
    g = bare.parts.index(part)
    return any(iou[p, g] >= 0.5 and ex.primitives[p].type == shape for p in range(len(iou)))


@pytest.mark.slow
def test_every_chair_leg_is_found():
    # obstacle seed 0: two legs' fine clusters (1165 and 623 voxels) gave random-sample
    # consensus no curved fit; the cylinder along each cluster's own axis finds them
    bare, ex, iou = _bare_float32("obstacle", 0)
    for k in range(4):
        assert _found_as(bare, ex, iou, f"chair_leg_{k}", "cylinder"), f"chair_leg_{k} missed"


@pytest.mark.slow
def test_a_handrail_and_a_post_stub_are_no_plane():
    # tunnel seed 2: one 2170-point plane held the handrail and the top of post 0
    bare, ex, iou = _bare_float32("tunnel", 2)
    assert _found_as(bare, ex, iou, "handrail", "cylinder")
    rail = bare.labels == bare.parts.index("handrail")
    for p, prim in enumerate(ex.primitives):
        if prim.type == "plane":
            assert ((ex.labels == p) & rail).sum() < 200, "a plane holds the handrail"


@pytest.mark.slow
def test_a_stair_edge_is_no_cylinder():
    # staircase seed 2: a cylinder of r 7 cm wrapped round riser 3 and its tread; no
    # staircase part but the handrail is curved
    bare, ex, iou = _bare_float32("staircase", 2)
    assert _found_as(bare, ex, iou, "riser_3", "plane")
    rail = bare.parts.index("handrail")
    for p, prim in enumerate(ex.primitives):
        if prim.type == "cylinder":
            assert iou[p, rail] >= 0.5 or (ex.labels == p).sum() < 1000, prim.radius
