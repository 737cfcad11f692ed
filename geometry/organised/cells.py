"""Cell-wise plane fits on the image grid (CAPE's planar patches, PEAC's nodes).

The depth image is cut into square cells of ``cell_px`` pixels; each cell's first and second
moments (count, Σp, Σppᵀ) give its least-squares plane in one batched eigen-decomposition, as
CAPE [1]_ (Sec. III-A) and PEAC [2]_ (Sec. 3.1, "initial graph") do. The moments are kept:
regions are fitted by adding them, never by touching pixels again.

Departures: CAPE sums with integral images so that cells of any size come from one pass; one
cell size is used here, so a reshape sums every cell at once. The planarity test is CAPE's
depth-dependent residual test, with the sensor model of :mod:`afford.geometry.noise` as σ(z);
cells seen almost edge-on (incidence beyond ``MAX_INCIDENCE_DEG``) are the flying pixels of
a depth edge and are never planar (PEAC rejects them by depth discontinuity instead).

References
----------
.. [1] P. F. Proença, Y. Gao, "Fast Cylinder and Plane Extraction from Depth Cameras for
       Visual Odometry", IROS 2018.
.. [2] C. Feng, Y. Taguchi, V. R. Kamat, "Fast Plane Extraction in Organized Point Clouds
       Using Agglomerative Hierarchical Clustering", ICRA 2014.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..noise import NoiseModel

#: A cell's plane is fitted on a block spanning at least this many depth quantisation steps.
BLOCK_SPAN_STEPS = 4.0
#: ... and at least this wide, m (0: near cells keep their own plane, so small faces stay apart).
MIN_BLOCK_M = 0.0
#: Largest block radius, cells (a block of at most 7 × 7 cells).
MAX_BLOCK_RADIUS = 3

#: Cells whose plane is seen at a larger angle between normal and viewing ray are veils, deg.
MAX_INCIDENCE_DEG = 85.0


@dataclass(frozen=True, eq=False)
class Cells:
    """Moments and planes of the (Hc, Wc) cells of an image, flattened to Hc·Wc rows.

    ``count`` (C,), ``sum`` (C, 3), ``outer`` (C, 3, 3): moments of the valid pixels;
    ``mean`` (C, 3), ``normal`` (C, 3) unit, towards the sensor; ``rms`` (C,) m, plane residual;
    ``range_m`` (C,) distance of the mean from the sensor; ``planar`` (C,) bool;
    ``pixels`` (C, cell_px²) pixel indices of each cell into the flattened image;
    ``pixel_rad`` the angle between neighbouring pixels' rays (`pixel_angle`).
    """

    shape: tuple[int, int]
    count: np.ndarray
    sum: np.ndarray
    outer: np.ndarray
    mean: np.ndarray
    normal: np.ndarray
    rms: np.ndarray
    range_m: np.ndarray
    planar: np.ndarray
    pixels: np.ndarray
    pixel_rad: float


def plane_of_moments(count, total, outer):
    """Least-squares planes of moment sums: (mean, unit normal, RMS residual), batched.

    ``count`` (K,), ``total`` (K, 3), ``outer`` (K, 3, 3); the normal is the eigenvector of
    the scatter matrix with the smallest eigenvalue, whose square root over n is the RMS.
    """
    n = np.maximum(count, 1)[:, None]
    mean = total / n
    cov = outer / n[:, :, None] - mean[:, :, None] * mean[:, None, :]
    w, v = np.linalg.eigh(cov)
    return mean, v[:, :, 0], np.sqrt(np.maximum(w[:, 0], 0.0))


def cell_planes(
    points: np.ndarray,
    valid: np.ndarray,
    shape: tuple[int, int],
    origin: np.ndarray,
    noise: NoiseModel,
    *,
    cell_px: int,
    min_valid_fraction: float,
    planar_sigmas: float,
) -> Cells:
    """The cells of an organised cloud and which of them are planar.

    Parameters
    ----------
    points : (H·W, 3) float64
        The image's points in row-major order, metres; invalid rows may hold anything.
    valid : (H·W,) bool
    shape : (H, W)
    origin : (3,) sensor position, metres.
    noise : sensor noise model; σ(z) scales the planarity test.
    cell_px : cell side, pixels; rows and columns beyond the last whole cell are left out.
    min_valid_fraction : a cell needs this fraction of valid pixels to be fitted.
    planar_sigmas : a cell is planar when its RMS residual is at most this many σ(z).
    """
    h, w = shape
    hc, wc = h // cell_px, w // cell_px
    idx = np.arange(h * w).reshape(h, w)[: hc * cell_px, : wc * cell_px]
    pixels = idx.reshape(hc, cell_px, wc, cell_px).transpose(0, 2, 1, 3).reshape(hc * wc, -1)
    ok = valid[pixels]
    p = np.where(
        ok[:, :, None], np.take(points, pixels, axis=0) - origin, 0.0
    )  # about the sensor: stable sums
    count = ok.sum(axis=1).astype(np.float64)
    total = p.sum(axis=1)
    outer = np.einsum("cki,ckj->cij", p, p)
    mean = total / np.maximum(count, 1)[:, None] + origin
    ray = mean - origin
    range_m = np.linalg.norm(ray, axis=1)
    # The plane of a far cell is fitted on a block of cells around it: a cell must span several
    # quantisation steps q(z) of the depth, or its pixels lie on one step and its "normal" is
    # the viewing direction (Kinect: q = 7 cm at 4.7 m, where 8 pixels span 6.5 cm).
    pixel_rad = pixel_angle(points, valid, shape, origin)
    span = cell_px * pixel_rad * range_m  # lateral size of one cell, m
    need = np.maximum(BLOCK_SPAN_STEPS * noise.quant_per_m * range_m**2, MIN_BLOCK_M)
    k = np.clip(np.ceil((need / np.maximum(span, 1e-9) - 1.0) / 2.0), 0, MAX_BLOCK_RADIUS)
    k = np.where(np.isfinite(k), k, 0).astype(np.int64)
    b_count, b_total, b_outer = _block_moments(count, total, outer, (hc, wc), k)
    _, normal, rms = plane_of_moments(b_count, b_total, b_outer)
    flip = np.einsum("ij,ij->i", normal, ray) > 0  # normals towards the sensor
    normal[flip] *= -1
    cos_inc = np.abs(np.einsum("ij,ij->i", normal, ray)) / np.maximum(range_m, 1e-9)
    enough = count >= min_valid_fraction * cell_px * cell_px
    with np.errstate(invalid="ignore"):
        planar = (
            enough
            & (rms <= planar_sigmas * noise.sigma(range_m))
            & (cos_inc >= np.cos(np.deg2rad(MAX_INCIDENCE_DEG)))
        )
    return Cells(
        (hc, wc), count, total, outer, mean, normal, rms, range_m, planar, pixels, pixel_rad
    )


def pixel_angle(
    points: np.ndarray, valid: np.ndarray, shape: tuple[int, int], origin: np.ndarray
) -> float:
    """Angle (rad) between neighbouring pixels' rays from ``origin``: the median over valid
    horizontal neighbours of every 8th row (1/f for a pinhole camera; depth noise and
    quantisation do not enter, as they move a point along its ray)."""
    h, w = shape
    ray = points.reshape(h, w, 3)[::8] - origin
    ok = valid.reshape(h, w)[::8]
    pair = ok[:, 1:] & ok[:, :-1]
    a, b = ray[:, 1:][pair], ray[:, :-1][pair]
    if not len(a):
        return 1.0 / 575.0
    cos = np.einsum("ij,ij->i", a, b) / (np.linalg.norm(a, axis=1) * np.linalg.norm(b, axis=1))
    return float(np.median(np.arccos(np.clip(cos, -1.0, 1.0))))


def _block_moments(count, total, outer, shape: tuple[int, int], k: np.ndarray):
    """Moments summed over the (2k+1)² cells around each cell (clipped at the image border),
    by integral images over the cell grid (CAPE's summed-area tables, one level up)."""
    hc, wc = shape
    flat = np.concatenate([count[:, None], total, outer.reshape(-1, 9)], axis=1)
    sat = np.zeros((hc + 1, wc + 1, flat.shape[1]))
    sat[1:, 1:] = flat.reshape(hc, wc, -1).cumsum(axis=0).cumsum(axis=1)
    i, j = np.divmod(np.arange(hc * wc), wc)
    i0, i1 = np.clip(i - k, 0, hc), np.clip(i + k + 1, 0, hc)
    j0, j1 = np.clip(j - k, 0, wc), np.clip(j + k + 1, 0, wc)
    block = sat[i1, j1] - sat[i0, j1] - sat[i1, j0] + sat[i0, j0]
    return block[:, 0], block[:, 1:4], block[:, 4:].reshape(-1, 3, 3)
