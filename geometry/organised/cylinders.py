"""Cylinders from the cell segments no plane explains (CAPE's cylinder fitting).

Cells that no plane region took but that are locally flat are grown into smooth segments: a
neighbour joins when its normal is within ``smooth_angle_deg`` of the current cell's and its
centroid lies near the current cell's tangent plane, so the normal may turn along the segment
(CAPE [1]_ Sec. III-C grows the same way, then tests each segment for a plane). A segment is a
cylinder when its cell normals all lie nearly in one plane (the axis is that plane's normal:
the eigenvector of Σ n nᵀ with the smallest eigenvalue), turn by at least ``min_arc_deg`` round
it, and a circle fits the segment's pixels projected along the axis within the noise.

Departures: CAPE fits the cylinder by a RANSAC on the cells' normals and centroids and then
least squares on them; here the axis comes from the normals' scatter (no sampling) and the
circle from the pixels themselves, by the algebraic fit of Kåsa [3]_ followed by a few
Gauss-Newton steps of the geometric fit.

References
----------
.. [1] P. F. Proença, Y. Gao, IROS 2018 (see :mod:`.cells`).
.. [3] I. Kåsa, "A circle fitting procedure and its error analysis", IEEE Trans. Instrum.
       Meas. 25(1), 1976.
"""

from __future__ import annotations

import numpy as np

from ..fit.cylinder import orthonormal

#: Share of a segment's pixels that must lie within their threshold of the cylinder.
MIN_INLIER_FRACTION = 0.85
#: The cylinder's RMS residual must be at most this fraction of the segment's plane RMS.
PLANE_MARGIN = 0.5

#: Pixels a segment's cylinder test uses at most (every k-th of a larger segment).
MAX_FIT_POINTS = 20000


def fit_circle(u: np.ndarray, v: np.ndarray, iterations: int = 5):
    """Centre (2,) and radius of the circle through 2-D points: Kåsa, then Gauss-Newton."""
    a = np.stack([u, v, np.ones_like(u)], axis=1)
    sol, *_ = np.linalg.lstsq(a, -(u * u + v * v), rcond=None)
    cu, cv = -sol[0] / 2, -sol[1] / 2
    r = float(np.sqrt(max(cu * cu + cv * cv - sol[2], 1e-12)))
    for _ in range(iterations):
        du, dv = u - cu, v - cv
        d = np.sqrt(du * du + dv * dv) + 1e-12
        res = d - r
        jac = np.stack([-du / d, -dv / d, -np.ones_like(d)], axis=1)
        step, *_ = np.linalg.lstsq(jac, -res, rcond=None)
        cu, cv, r = cu + step[0], cv + step[1], r + step[2]
    return np.array([cu, cv]), abs(float(r))


def cylinder_of_segment(
    points: np.ndarray,
    cell_normals: np.ndarray,
    *,
    radius_range_m: tuple[float, float],
    min_arc_deg: float,
    eps_m: np.ndarray,
    pix: np.ndarray | None = None,
) -> dict | None:
    """The cylinder ``{"axis", "axis_point", "radius"}`` of one segment, or None.

    ``points`` (N, 3) the segment's valid pixels, ``cell_normals`` (K, 3) its cells' normals,
    ``eps_m`` (N,) each pixel's inlier distance; at least ``MIN_INLIER_FRACTION`` of the pixels must
    lie within it of the fitted surface, and its residual be well below their plane's. With
    ``pix``, ``points`` and ``eps_m`` are the whole frame's and the segment's pixels are those
    indices (only the every k-th the test uses is gathered).
    """
    n = len(points) if pix is None else len(pix)
    if len(cell_normals) < 4 or n < 50:
        return None
    w, v = np.linalg.eigh(cell_normals.T @ cell_normals)
    if w[0] > 0.05 * w.sum():  # the normals do not lie in one plane: no single axis
        return None
    axis = v[:, 0]
    e1, e2 = orthonormal(axis)
    # arc: the spread of the normals round the axis
    ang = np.arctan2(cell_normals @ e2, cell_normals @ e1)
    spread = _angular_span(ang)
    if np.rad2deg(spread) < min_arc_deg:
        return None
    step = max(1, n // MAX_FIT_POINTS)
    if pix is None:
        points, eps_m = points[::step], eps_m[::step]
    else:
        points, eps_m = np.take(points, pix[::step], axis=0), eps_m[pix[::step]]
    centre = points.mean(axis=0)
    q = points - centre
    c2, r = fit_circle(q @ e1, q @ e2)
    lo, hi = radius_range_m
    if not lo <= r <= hi:
        return None
    axis_point = centre + c2[0] * e1 + c2[1] * e2
    d = q - (axis_point - centre)
    radial = d - np.outer(d @ axis, axis)
    dist = np.abs(np.linalg.norm(radial, axis=1) - r)
    if np.mean(dist <= eps_m) < MIN_INLIER_FRACTION:
        return None
    # a cylinder must explain the pixels clearly better than their plane (a wall's cells,
    # whose normals scatter with the noise, fit a wide circle within the noise too)
    _, _, vt = np.linalg.svd(q, full_matrices=False)
    plane_rms = float(np.sqrt(np.mean((q @ vt[2]) ** 2)))
    if np.sqrt(np.mean(dist**2)) > PLANE_MARGIN * plane_rms:
        return None
    return {"axis": axis, "axis_point": axis_point, "radius": r}


def _angular_span(ang: np.ndarray) -> float:
    """Smallest arc (rad) that holds every angle of ``ang``."""
    a = np.sort(np.mod(ang, 2 * np.pi))
    gaps = np.diff(np.concatenate([a, a[:1] + 2 * np.pi]))
    return float(2 * np.pi - gaps.max())


def grow_cylinder(
    params: dict,
    mask: np.ndarray,
    points: np.ndarray,
    valid: np.ndarray,
    eps_m: np.ndarray,
    cell_pixels: np.ndarray,
    cell_shape: tuple[int, int],
    *,
    min_share: float = 0.7,
    rounds: int = 8,
) -> np.ndarray:
    """``mask`` (C,) grown by the neighbouring cells whose valid pixels lie on the cylinder
    (at least ``min_share`` within ``eps_m``), ring by ring: the cells of a mug that its smooth
    segment missed (adjacent normals turn by cell width / radius, 20° for 1.4 cm cells on a
    4 cm mug) would otherwise seed planes that take its pixels."""
    from .refine import dilate_cells

    mask = mask.copy()
    for _ in range(rounds):
        ring = np.flatnonzero(dilate_cells(mask, cell_shape) & ~mask)
        if not len(ring):
            break
        pix = cell_pixels[ring]
        ok = valid[pix]
        d = np.full(pix.shape, np.inf)
        d[ok] = _surface_distance(params, np.take(points, pix[ok], axis=0)) / eps_m[pix[ok]]
        n_ok = ok.sum(axis=1)
        share = (d <= 1.0).sum(axis=1) / np.maximum(n_ok, 1)
        add = ring[(share >= min_share) & (n_ok >= 0.25 * pix.shape[1])]
        if not len(add):
            break
        mask[add] = True
    return mask


def _surface_distance(params: dict, pts: np.ndarray) -> np.ndarray:
    axis = np.asarray(params["axis"], dtype=np.float64)
    d = pts - params["axis_point"]
    radial = d - np.outer(d @ axis, axis)
    return np.abs(np.linalg.norm(radial, axis=1) - params["radius"])
