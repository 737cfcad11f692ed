"""A cylinder fit that is the edge of two planes, split back into the two faces.

Without sensor positions the range, and so the inlier threshold, is read from the noise; at
the far edge of a stair tread it is 3-5 cm, and a cylinder of 7-10 cm radius wrapped round the
edge of a riser and its tread explains both faces' points near the edge as well as the two
planes do (the generated staircase, bare, seeds 2-3: one cylinder of 9-16 k points, most of
riser 3, and the riser and tread both missed). Curvature is only evidence when the curved fit
beats the two-plane explanation: the points are cut at an angle round the cylinder's axis
into two sides, each side's plane fitted by least squares, and at a third of the threshold
(about one noise σ, as `algorithm1._flat_explains` compares a cylinder with one plane) the
two planes are compared with the cylinder. When they explain at least as many points, the fit
becomes the two planes, for consolidation to join to the faces they belong to. Departure from
Algorithm 1, whose model choice compares single models only; used only without sensor
positions.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np

from ..fit import cylinder as cylinder_fit
from ._fits import _distance_to, _Found

#: Angles (fractions of the points, by their angle round the axis) at which the two sides are
#: cut; the best cut counts.
CUTS = (0.2, 0.3, 0.4, 0.5, 0.6, 0.7, 0.8)
#: The thresholds of the comparison, as a fraction of each point's inlier threshold.
TIGHT = 0.35


def _plane_through(q: np.ndarray) -> dict:
    """The least-squares plane of the (N, 3) points ``q``: ``normal · x + offset = 0``."""
    centre = q.mean(axis=0)
    _, _, vt = np.linalg.svd(q - centre, full_matrices=False)
    return {"normal": vt[2], "offset": float(-vt[2] @ centre)}


def split_edge(
    f: _Found, raw: np.ndarray, eps_raw: np.ndarray, *, min_radius_m: float
) -> list[_Found]:
    """``[f]``, or the two plane fits of ``f`` when it is a cylinder of at least
    ``min_radius_m`` that two planes meeting at an edge explain at least as well (see the
    module).

    Thin cylinders are left alone: where the noise is as large as the radius (a 2 cm rail,
    bare), two planes explain a half-seen tube as well as the tube does (the generated tunnel's
    posts: 2 926 against 2 531 points at a third of the threshold), and the thin pass and the
    strip-to-stick test have judged them on their shape already. Pipes of 5-8 cm keep their
    curvature: two planes never explained them as well on the generated scenes.
    """
    if f.shape != "cylinder" or len(f.raw) < 100 or f.params["radius"] < min_radius_m:
        return [f]
    q, tight = raw[f.raw], TIGHT * eps_raw[f.raw]
    curved = int((_distance_to(f, q) <= tight).sum())
    axis, point = f.params["axis"], f.params["axis_point"]
    radial = q - point
    radial -= np.outer(radial @ axis, axis)
    u, w = cylinder_fit.orthonormal(axis)
    mean = radial.mean(axis=0)
    start = np.arctan2(mean @ w, mean @ u) + np.pi  # angles measured from the side unseen
    angle = (np.arctan2(radial @ w, radial @ u) - start) % (2 * np.pi)
    order = np.argsort(angle, kind="stable")
    best, best_cut = curved, None

    for frac in CUTS:
        k = int(frac * len(q))
        sides = (order[:k], order[k:])
        if min(len(s) for s in sides) < 50:
            continue
        planes = [_plane_through(q[s]) for s in sides]
        d = np.min([np.abs(q @ p["normal"] + p["offset"]) for p in planes], axis=0)
        flat = int((d <= tight).sum())
        if flat >= best:
            best, best_cut = flat, (sides, planes)
    if best_cut is None:
        return [f]

    sides, planes = best_cut
    return [
        replace(f, shape="plane", params=p, raw=f.raw[np.sort(s)], voxels=None)
        for s, p in zip(sides, planes, strict=True)
    ]
