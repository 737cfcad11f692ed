"""A thin cylinder read off the shape of a point set: its long axis and its cross-section.

A post, a rail or a chair leg whose depth noise is as large as its radius (beyond about 2 m, or
in a bare fused cloud whose range is only read from the noise) does not show its curvature in
its normals, and random-sample consensus on them draws axis hypotheses that depend on which
points are drawn (issue 14: a cloud moved by 1e-7 m by float32 rounding found a chair leg or
lost it). Its shape does not: it is elongated, and seen along its long axis its points are a
compact blob no wider than a thin cylinder. The cylinder starts on that axis, its radius at
half the mean spread across it, and is refitted by geometric least squares on the points.
Departure from Algorithm 1, which samples every hypothesis; deterministic for given points.
"""

from __future__ import annotations

import numpy as np

from ..fit import cylinder as cylinder_fit
from ..fit.model import ShapeParams


def stick_cylinder(
    q: np.ndarray, radius_range_m: tuple[float, float], *, elongation: float = 4.0
) -> ShapeParams | None:
    """The cylinder of the stick the (N, 3) points ``q`` are, or None when they are not one.

    A stick: the first singular value of the centred points at least ``elongation`` times the
    second, and its body (10-90 % along the long axis: the ends meet floors and rails) at most
    ``2 * radius_range_m[1]`` across (5-95 % spread) and at least a third as thick as it is wide
    (a strip of a real plane is thin across). The refitted cylinder is returned when its
    radius stays within ``radius_range_m``, else the starting one.
    """
    centre = q.mean(axis=0)
    _, sv, vt = np.linalg.svd(q[:: max(1, len(q) // 5000)] - centre, full_matrices=False)
    if sv[0] < elongation * sv[1]:  # not elongated
        return None
    along = (q - centre) @ vt[0]
    lo_t, hi_t = np.percentile(along, [10.0, 90.0])
    body = (along > lo_t) & (along < hi_t)
    uv = (q[body] - centre) @ vt[1:].T
    lo_w, hi_w = np.percentile(uv, [5.0, 95.0], axis=0)
    width = hi_w - lo_w  # across the band, then through it (sv order: width[0] >= width[1])
    lo, hi = radius_range_m
    if width.max() > 2.0 * hi or width.min() < width.max() / 3.0:
        return None
    mid = np.median(uv, axis=0)
    start = {
        "axis": vt[0],
        "axis_point": centre + mid[0] * vt[1] + mid[1] * vt[2],
        "radius": float(np.clip(width.mean() / 4.0, lo, hi)),
    }
    fit = cylinder_fit.refine(q, np.zeros_like(q), start)
    return fit if lo <= fit["radius"] <= hi else start
