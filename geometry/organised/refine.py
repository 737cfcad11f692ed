"""Pixel-level boundary refinement: each valid pixel near a primitive's cells joins the nearest
surface within its threshold (CAPE [1]_ Sec. III-D refines the cells on a segment's boundary
pixel by pixel; PEAC [2]_ likewise re-assigns the boundary pixels of its regions).

A primitive's candidate pixels are those of its own cells and of the cells one step around them
(the boundary, and the cells no plane took: the pixel-wide rim of a box face, a shadowed strip);
a pixel joins when its distance to the surface is within its own ``eps`` and, claimed by
several, the primitive where that distance is the smallest fraction of ``eps``.

Departure: CAPE refines only the boundary cells and keeps the interior cells whole; every
candidate pixel is tested here, so outliers inside a cell (flying pixels) stay unlabelled, as
on the points path.

References
----------
.. [1] P. F. Proença, Y. Gao, IROS 2018 (see :mod:`.cells`).
.. [2] C. Feng, Y. Taguchi, V. R. Kamat, ICRA 2014 (see :mod:`.cells`).
"""

from __future__ import annotations

import numpy as np

from ..fit import ransac
from ._refine_kernels import (
    candidate_pixels,
    members_order,
    normals_from_neighbours,
    take_plane_pixels,
)


def dilate_cells(mask: np.ndarray, shape: tuple[int, int], cells: int = 1) -> np.ndarray:
    """``mask`` (C,) grown by ``cells`` cells in the 8-neighbourhood of the (Hc, Wc) grid (a
    (2·cells+1)² square: the 3×3 dilation ``cells`` times), along the rows, then the columns."""
    g = mask.reshape(shape)
    rows = g.copy()
    for d in range(1, cells + 1):
        rows[d:] |= g[:-d]
        rows[:-d] |= g[d:]
    out = rows.copy()
    for d in range(1, cells + 1):
        out[:, d:] |= rows[:, :-d]
        out[:, :-d] |= rows[:, d:]
    return out.ravel()


def pixel_normals(
    points: np.ndarray,
    shape: tuple[int, int],
    step_px: np.ndarray,
    steps=(2, 4, 8, 16),
    valid: np.ndarray | None = None,
) -> np.ndarray:
    """Unit normal per pixel (H·W, 3) from its image neighbours ``s`` pixels away (the cross
    product of the central differences along the row and the column), ``s`` the smallest of
    ``steps`` at least ``step_px`` (H·W,) of the pixel (wide enough to span the depth
    quantisation steps, as the points path's normal radius grows with range); NaN where a
    neighbour is invalid or beyond the border, and with ``valid`` (H·W,) bool at the pixels
    outside it (computed only at those in it). The sign is arbitrary."""
    h, w = shape
    out = np.full((h * w, 3), np.nan)
    at = np.arange(h * w) if valid is None else np.flatnonzero(valid)
    pick = np.searchsorted(np.asarray(steps), np.minimum(step_px[at], steps[-1]))
    normals_from_neighbours(  # compiled: numpy's cross product and norm, per pixel
        np.ascontiguousarray(points, dtype=np.float64), h, w, at.astype(np.int64, copy=False),
        pick.astype(np.int64, copy=False), np.asarray(steps, dtype=np.int64), out,
    )  # fmt: skip
    return out


def _surface_normals(shape: str, params: dict, pts: np.ndarray, keep: np.ndarray) -> np.ndarray:
    """Unit normals of the surface at (the foot of) ``pts[keep]``, sign arbitrary (a plane's
    never gathers ``pts``)."""
    if shape == "plane":
        return np.broadcast_to(np.asarray(params["normal"], dtype=np.float64), (len(keep), 3))
    pts = np.take(pts, keep, axis=0)
    axis = np.asarray(params["axis"], dtype=np.float64)
    d = pts - params["axis_point"]
    radial = d - np.outer(d @ axis, axis)
    return radial / np.maximum(np.linalg.norm(radial, axis=1, keepdims=True), 1e-12)


def assign_pixels(
    points: np.ndarray,
    valid: np.ndarray,
    eps_m: np.ndarray,
    cell_pixels: np.ndarray,
    cell_shape: tuple[int, int],
    surfaces: list[tuple[str, dict, np.ndarray]],
    *,
    normals: np.ndarray | None = None,
    cos_min: np.ndarray | None = None,
    reach_cells: int = 1,
) -> np.ndarray:
    """Primitive index per pixel (H·W,), -1 for none.

    ``surfaces`` holds ``(shape, params, cell_mask)`` per primitive; ``eps_m`` (H·W,) each
    pixel's distance threshold; ``cell_pixels`` (C, k) the pixel indices of each cell. With
    ``normals`` (H·W, 3, `pixel_normals`) and ``cos_min`` (H·W,), a pixel joins only a surface
    within its normal tolerance, as an inlier of Algorithm 1 must (a wall pixel just above a
    counter top is within the counter plane's distance threshold, not within its normal
    tolerance); pixels without a normal are judged by distance alone. ``reach_cells``: how
    many cells round a primitive's own its candidate pixels come from.
    """
    label = np.full(len(valid), -1, dtype=np.int64)
    best = np.full(len(valid), 1.0)  # fraction of eps of the best surface so far
    with_normals = normals is not None and cos_min is not None
    if with_normals:
        normals = np.ascontiguousarray(normals, dtype=np.float64)
        cos_min = np.ascontiguousarray(cos_min, dtype=np.float64)
    eps_m = np.ascontiguousarray(eps_m, dtype=np.float64)
    cell_pixels = np.ascontiguousarray(cell_pixels, dtype=np.int64)
    valid_u8 = np.ascontiguousarray(valid, dtype=bool).view(np.uint8)
    for k, (shape, params, cmask) in enumerate(surfaces):
        # compiled: the valid pixels of the cells within reach_cells of the primitive's
        cmask_u8 = np.ascontiguousarray(cmask, dtype=bool).view(np.uint8)
        pix = candidate_pixels(cmask_u8, *cell_shape, reach_cells, cell_pixels, valid_u8)
        pts = np.take(points, pix, axis=0)  # np.take: 4x faster than points[pix] on rows
        d = ransac.distance(shape, params, pts)  # >= 0, a new array
        if shape == "plane":  # the compiled test: the same steps as below, in one pass
            take_plane_pixels(
                pix, np.ascontiguousarray(d), eps_m, best, label, k,
                normals if with_normals else _NO_NORMALS,
                np.ascontiguousarray(params["normal"], dtype=np.float64),
                cos_min if with_normals else _NO_COS, with_normals,
            )  # fmt: skip
            continue
        d /= eps_m[pix]
        b = best[pix]
        if with_normals:
            near = d <= b
            keep = np.flatnonzero(near)
            pix, d, b = pix[keep], d[keep], b[keep]
            normal = _surface_normals(shape, params, pts, keep)
            c = np.abs(np.einsum("ij,ij->i", np.take(normals, pix, axis=0), normal))
            d = np.where(c < cos_min[pix], np.inf, d)  # NaN normals compare False: kept
        better = d <= b
        pix = pix[better]
        best[pix] = d[better]
        label[pix] = k
    return label


_NO_NORMALS = np.zeros((0, 3))
_NO_COS = np.zeros(0)


def members_of(label: np.ndarray, n: int) -> list[np.ndarray]:
    """Indices of the entries of ``label`` equal to 0, 1, ..., n-1, each increasing: one
    compiled counting sort (`_refine_kernels.members_order`), not n scans (nor a sort)."""
    label = np.ascontiguousarray(label, dtype=np.int64)
    order = np.empty(len(label), dtype=np.intp)
    bounds = np.empty(n + 1, dtype=np.intp)
    members_order(label, n, order, bounds)
    return [order[bounds[k] : bounds[k + 1]] for k in range(n)]
