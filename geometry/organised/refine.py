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


def dilate_cells(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """``mask`` (C,) grown by one cell in the 8-neighbourhood of the (Hc, Wc) grid."""
    g = mask.reshape(shape)
    p = np.pad(g, 1)
    h, w = shape
    out = np.zeros_like(g)
    for i in range(3):
        for j in range(3):
            out |= p[i : i + h, j : j + w]
    return out.ravel()


def assign_pixels(
    points: np.ndarray,
    valid: np.ndarray,
    eps_m: np.ndarray,
    cell_pixels: np.ndarray,
    cell_shape: tuple[int, int],
    surfaces: list[tuple[str, dict, np.ndarray]],
) -> np.ndarray:
    """Primitive index per pixel (H·W,), -1 for none.

    ``surfaces`` holds ``(shape, params, cell_mask)`` per primitive; ``eps_m`` (H·W,) each
    pixel's distance threshold; ``cell_pixels`` (C, k) the pixel indices of each cell.
    """
    label = np.full(len(valid), -1, dtype=np.int64)
    best = np.full(len(valid), 1.0)  # fraction of eps of the best surface so far
    for k, (shape, params, cmask) in enumerate(surfaces):
        pix = cell_pixels[dilate_cells(cmask, cell_shape)].ravel()
        pix = pix[valid[pix]]
        d = np.abs(ransac.distance(shape, params, points[pix])) / eps_m[pix]
        better = d <= best[pix]
        pix = pix[better]
        best[pix] = d[better]
        label[pix] = k
    return label
