"""Merging fits of one surface that RANSAC returned in pieces (used after each pass)."""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from .._kdtree import cKDTree
from ..fit import ransac
from ..voxel import column_max, column_min
from ._fits import _at_most, _distance_to, _Found, _radii, _same_layer_group
from .params import ExtractParams


def _similar(a: _Found, b: _Found, tol_m: float, max_angle_deg: float = 10.0) -> bool:
    """Do two fits of one shape describe the same surface (parameters only)?

    ``tol_m`` is the distance threshold at their range: radii and axes may differ by that much
    (thin cylinders' radii are no better known than the noise).
    """
    if a.shape != b.shape:
        return False
    cos10 = np.cos(np.deg2rad(max_angle_deg))
    if a.shape == "plane":
        return abs(float(a.params["normal"] @ b.params["normal"])) >= cos10
    ra, rb = a.params["radius"], b.params["radius"]
    if abs(ra - rb) > max(0.2 * max(ra, rb), tol_m):
        return False
    if a.shape == "sphere":
        gap = float(np.linalg.norm(a.params["center"] - b.params["center"]))
        return gap < max(0.3 * max(ra, rb), tol_m)
    if abs(float(a.params["axis"] @ b.params["axis"])) < cos10:
        return False
    d = b.params["axis_point"] - a.params["axis_point"]
    d = d - (d @ a.params["axis"]) * a.params["axis"]
    return float(np.linalg.norm(d)) < max(0.5 * max(ra, rb), tol_m)


def _box_gap(a: np.ndarray, b: np.ndarray) -> float:
    """Distance between the axis-aligned bounding boxes of point sets ``a`` and ``b`` (m): a
    lower bound of every distance between a point of ``a`` and a point of ``b``."""
    return _bounds_gap(_bounds(a), _bounds(b))


def _bounds(a: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Lower and upper corners of the axis-aligned bounding box of the (N, 3) points ``a``
    (column by column: numpy's reduction over the long axis of a C array was 4× slower, and
    these boxes of fits of up to 0.8 M raw points were half of the 1.5 M bare cloud's
    consolidation)."""
    return column_min(a), column_max(a)


def _bounds_of(pts: np.ndarray, idx: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """`_bounds` of ``pts[idx]`` (``take`` gathers faster than fancy indexing)."""
    return _bounds(pts.take(idx, axis=0))


def _bounds_gap(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    """Distance between two boxes given by their corners (`_bounds`), m."""
    apart = np.maximum(np.maximum(b[0] - a[1], a[0] - b[1]), 0.0)
    return float(np.sqrt(apart @ apart))


def _merge_similar(
    found: list[_Found],
    pts,
    eps,
    params: ExtractParams,
    *,
    max_angle_deg: float = 10.0,
    on: str = "voxels",
) -> list[_Found]:
    """Merge fits of one surface that RANSAC returned in pieces (far walls in slabs, a pipe or
    a tunnel in arcs, a leg in stubs).

    Two fits merge when they have one shape and similar parameters, touch (planes: closer than
    the clustering tolerance; cylinders and spheres: closer than ``merge_gap_m``, since a
    tunnel wall split by the shadow of a pipe in front of it is one surface, while stair treads
    17 cm apart are not one plane), and one refitted model explains their union about as well
    as each explains its own points (inlier fraction within the distance thresholds, at least
    90 % of theirs). Merging repeats until no pair qualifies. ``on`` names the point sets
    compared, ``"voxels"`` (indices into the coarse voxel cloud) or ``"raw"``.
    """
    groups = list(found)
    rng = np.random.default_rng(0)

    def sample(idx: np.ndarray) -> np.ndarray:
        return _at_most(idx, 3000, rng)

    def inlier_fraction(f: _Found, idx: np.ndarray) -> float:
        return float(np.mean(_distance_to(f, pts[idx]) <= eps[idx]))

    own = [inlier_fraction(f, sample(getattr(f, on))) for f in groups]
    # each group's whole box: a sample's box lies inside it, so whole boxes farther apart than
    # the reach settle a pair before its samples are gathered (the samples are still drawn, to
    # keep the random stream)
    boxes = [_bounds_of(pts, getattr(f, on)) if len(getattr(f, on)) else None for f in groups]
    changed = True
    while changed:
        changed = False
        for i in range(len(groups)):
            for j in range(i + 1, len(groups)):
                a, b = groups[i], groups[j]
                if a.shape != b.shape or _same_layer_group(a, b):
                    continue
                ia, ib = getattr(a, on), getattr(b, on)
                # planes compare normals alone: their tolerance is never read (the median of
                # 400 thresholds per pair of planes was a third of the merge's CPU)
                tol = (
                    0.0 if a.shape == "plane" else float(np.median(eps[np.r_[ia[:200], ib[:200]]]))
                )
                if not _similar(a, b, 2.0 * tol, max_angle_deg):
                    continue
                sa, sb = sample(ia), sample(ib)
                reach = params.merge_gap_m if a.shape != "plane" else params.cluster_tolerance_m
                reach = max(reach, params.cluster_tolerance_m)
                if boxes[i] is not None and boxes[j] is not None:
                    if _bounds_gap(boxes[i], boxes[j]) > reach:
                        continue
                pa, pb = pts[sa], pts[sb[:: max(1, len(sb) // 1000)]]
                # No point of one is nearer the other than their bounding boxes are: boxes
                # farther apart than `reach` settle it without a KD-tree (most parallel planes
                # of a room, which `_similar` lets through, are metres apart).
                if _box_gap(pa, pb) > reach:
                    continue
                if cKDTree(pa).query(pb, k=1)[0].min() > reach:
                    continue
                union = np.concatenate([ia, ib])
                mod = ransac.SHAPES[a.shape]
                big = a if len(ia) >= len(ib) else b
                su = sample(union)
                refit = mod.refine(pts[su], np.zeros((len(su), 3)), big.params)
                lo, hi = _radii(a.shape, params.radius_range_m, params)
                if a.shape != "plane" and not lo <= refit["radius"] <= hi:
                    refit = big.params  # a thin refit can leave the range: keep the model
                merged = replace(big, params=refit, **{on: union})
                frac = inlier_fraction(merged, su)
                expect = (own[i] * len(ia) + own[j] * len(ib)) / len(union)
                if frac < 0.9 * expect:
                    continue
                groups[i], own[i] = merged, frac
                if boxes[i] is not None and boxes[j] is not None:
                    boxes[i] = (np.minimum(boxes[i][0], boxes[j][0]),
                                np.maximum(boxes[i][1], boxes[j][1]))  # fmt: skip
                else:
                    boxes[i] = _bounds_of(pts, union)
                del groups[j], own[j], boxes[j]
                changed = True
                break
            if changed:
                break
    return groups
