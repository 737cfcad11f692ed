"""The residual pass: Algorithm 1 on the valid pixels no grid primitive took.

The grid stages find the planes (and the cylinders large enough for whole cells) of an
organised frame; what they leave is clutter, typically 5-20 % of the valid pixels: mugs,
bottles, balls, cables, the small faces of objects. The points path covers it with small
planes, cylinders and spheres from the paper's Algorithm 1 [1]_; this pass runs that very loop
(:func:`afford.geometry.decompose.algorithm1.coarse_pass`, as the points path calls it) on the
residual alone:

1. the residual pixels are voxelised at ``voxel_m`` (τmin and τmax count voxel points, as on
   the points path);
2. each voxel's normal is the mean of its pixels' normals, each from the moments of the
   residual pixels in a block of grid cells round it at the points path's normal radius
   (`block_normals`): no KD-tree radius search and no open3d (the image-grid normals of
   `refine.pixel_normals` are NaN at a third of the residual pixels, which border invalid
   ones, and Algorithm 1 found 5 planes on them where it finds 11-13 on these);
3. the segments are the connected components of the residual voxels (link
   ``cluster_tolerance_m``), so each cluster of more than τmin voxels runs Algorithm 1 on its
   own, and the small ones are pooled, as in the points path;
4. Algorithm 1 fits plane, cylinder and sphere on each, keeps the best by its choice rule,
   splits the inliers by Euclidean clustering, and repeats while more than τmin points remain;
   pieces of one surface are merged (`decompose.merge`);
5. every residual pixel joins the fit of its voxel (or a neighbouring voxel) within its own
   distance threshold (`decompose.assign`); fits that label fewer than ``min_px`` pixels are
   dropped, and the rest refitted on their pixels, cylinders along the sensor rays
   (`decompose.refit._final_refit`).

Departures from the paper: Algorithm 1 runs only on what the grid left, not on every segment,
and its normals come from summed cell moments; the thresholds are the points path's (`_thresholds`).

References
----------
.. [1] P. Kaiser, T. Asfour et al., "Validation of Whole-Body Loco-Manipulation Affordances
       for Pushability and Liftability", IEEE-RAS Humanoids 2015 (Algorithm 1).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..voxel import group_keys, voxel_downsample, voxel_keys


@dataclass(frozen=True)
class ResidualFit:
    """One primitive of the residual pass: shape, fit parameters, the residual pixels it labels
    (indices into the raw valid points), its Algorithm 1 segment and iteration seed."""

    shape: str
    params: dict
    raw: np.ndarray
    segment: int
    seed: int


def voxel_mean_normals(normals: np.ndarray, inverse: np.ndarray, n_vox: int) -> np.ndarray:
    """(V, 3) unit normal per voxel: the mean of its points' (N, 3) oriented normals (NaN
    where a point has none; (0, 0, 0) where none of a voxel's points has one)."""
    n = np.nan_to_num(normals, nan=0.0)
    acc = np.stack([np.bincount(inverse, weights=n[:, k], minlength=n_vox) for k in range(3)], 1)
    norm = np.linalg.norm(acc, axis=1, keepdims=True)
    with np.errstate(invalid="ignore", divide="ignore"):
        return np.where(norm > 0, acc / norm, 0.0)


def block_moments(points: np.ndarray, radius_m: float) -> tuple:
    """The grid cells of side ``radius_m`` / 1.5 holding ``points`` (N, 3), and their moments:
    (sorted cell keys, each point's cell, the grid dimensions, point count, sum of points,
    sum of the six distinct products ``pᵢpⱼ``) per cell; what `block_normals` sums over a block.
    Kept by callers that want normals at one radius for several point subsets."""
    cell_m = float(radius_m) / 1.5
    keys, dims = voxel_keys(points, cell_m, pad=1)
    cells, inverse, count = group_keys(keys)
    n_c = len(cells)
    s1 = np.stack([np.bincount(inverse, weights=points[:, k], minlength=n_c) for k in range(3)], 1)
    s2 = np.stack(
        [
            np.bincount(inverse, weights=points[:, a] * points[:, b], minlength=n_c)
            for a, b in _PAIRS
        ],
        1,
    )
    return cells, inverse, dims, count, s1, s2


_PAIRS = [(0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)]


def block_normals(
    points: np.ndarray, *, radius_m: float, camera_origins, want: np.ndarray | None = None
) -> np.ndarray:
    """(N, 3) unit normal per point, turned towards the nearest of ``camera_origins``: the
    least-variance direction of the points in the 3 × 3 × 3 block of grid cells of side
    ``radius_m`` / 1.5 round the point's cell (a neighbourhood of about ``radius_m``, from the
    cells' summed moments: no KD-tree, no open3d; NaN where the block holds fewer than 3
    points). The signature of `afford.geometry.normals.estimate_normals`, whose radius
    neighbourhoods it stands in for. ``want`` (N,) bool: only those points' normals (NaN
    elsewhere; the same values, computed only for their cells)."""
    moments = block_moments(points, radius_m)
    if want is None:
        return normals_at(points, moments, None, camera_origins)
    out = np.full(points.shape, np.nan)
    idx = np.flatnonzero(want)
    out[idx] = normals_at(points, moments, idx, camera_origins)
    return out


def normals_at(points, moments, idx, camera_origins) -> np.ndarray:
    """`block_normals` of the points ``idx`` (every point when None) from the cell
    ``moments`` of `block_moments`: (len(idx), 3), the same values whatever the subset (each
    point's normal depends only on its block's moments)."""
    cells, inverse, dims, count, s1, s2 = moments
    n_c = len(cells)
    inv = inverse if idx is None else inverse[idx]
    need = np.arange(n_c) if idx is None else np.unique(inv)
    m0, m1, m2 = count[need].astype(np.float64), s1[need], s2[need]
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                if dx == dy == dz == 0:
                    continue
                nb = cells[need] + (dx * dims[1] + dy) * dims[2] + dz
                pos = np.minimum(np.searchsorted(cells, nb), n_c - 1)
                hit = np.flatnonzero(cells[pos] == nb)
                m0[hit] += count[pos[hit]]
                m1[hit] += s1[pos[hit]]
                m2[hit] += s2[pos[hit]]
    mu = m1 / m0[:, None]
    cov = np.empty((len(need), 3, 3))
    for k, (a, b) in enumerate(_PAIRS):
        cov[:, a, b] = cov[:, b, a] = m2[:, k] / m0 - mu[:, a] * mu[:, b]
    _, vec = np.linalg.eigh(cov)
    normal = np.full((n_c, 3), np.nan)
    normal[need] = vec[:, :, 0]
    normal[need[m0 < 3]] = np.nan
    out = normal[inv]
    pts = points if idx is None else points[idx]
    cams = np.asarray(camera_origins, dtype=np.float64).reshape(-1, 3)
    if len(cams) == 1:
        to_cam = cams[0] - pts
    else:
        d2 = ((pts[:, None, :] - cams[None]) ** 2).sum(axis=2)
        to_cam = cams[d2.argmin(axis=1)] - pts
    flip = np.einsum("ij,ij->i", out, to_cam) < 0
    out[flip] *= -1
    return out


def residual_pass(
    raw: np.ndarray,
    raw_label: np.ndarray,
    origin: np.ndarray,
    params,
    *,
    seed: int,
    min_px: int,
) -> list[ResidualFit]:
    """Algorithm 1 on the raw points ``raw`` (N, 3) whose ``raw_label`` is -1.

    ``origin`` is the sensor (3,), ``params`` the points path's `ExtractParams` (``voxel_m``,
    ``tau_min``, ``tau_max``, thresholds, radii). Returns the fits labelling at least ``min_px``
    residual points, largest first; their ``raw`` sets are disjoint.
    """
    from ..cluster import grid_components  # scipy, imported only when the pass runs
    from ..decompose._fits import _ranges, _thresholds
    from ..decompose.algorithm1 import coarse_pass
    from ..decompose.assign import _assign_raw
    from ..decompose.merge import _merge_similar
    from ..decompose.prepare import VoxelSegments
    from ..decompose.refit import _final_refit

    left = np.flatnonzero(raw_label < 0)
    if len(left) <= params.tau_min:
        return []
    pts = np.take(raw, left, axis=0)
    vox, inverse, _ = voxel_downsample(pts, params.voxel_m)
    if len(vox) <= params.tau_min:
        return []
    cams = np.asarray(origin, dtype=np.float64).reshape(1, 3)
    z_vox = _ranges(vox, cams)
    eps, cos_min = _thresholds(z_vox, params, floor_m=0.4 * params.voxel_m)
    seg = grid_components(vox, cell_m=params.cluster_tolerance_m, min_points=params.tau_min)
    seg = seg.astype(np.int64)
    ids, sizes = np.unique(seg[seg >= 0], return_counts=True)
    # at the points path's smallest normal radius, each voxel the mean of its points' normals
    nrm_px = block_normals(pts, radius_m=params.normal_radius_m, camera_origins=cams)
    nrm = voxel_mean_normals(nrm_px, inverse, len(vox))
    by_shape = dict.fromkeys(("plane", "cylinder", "sphere"), nrm)
    found = coarse_pass(
        vox, by_shape, eps, cos_min, VoxelSegments(seg, ids, sizes), params=params, seed=seed,
        report=lambda fraction: None,
    )  # fmt: skip
    if not found:
        return []
    found = _merge_similar(found, vox, eps, params)
    eps_raw, _ = _thresholds(_ranges(pts, cams), params, floor_m=0.5 * params.voxel_m)
    sub = _assign_raw(pts, eps_raw, vox, inverse, found, params.voxel_m)
    counts = np.bincount(sub[sub >= 0], minlength=len(found))
    origins = np.broadcast_to(cams, pts.shape)
    free = np.flatnonzero(sub < 0)
    out = []
    for k in np.argsort(-counts, kind="stable").tolist():
        if counts[k] < min_px:
            break
        f = found[k]
        f.raw = np.flatnonzero(sub == k)
        _final_refit(f, pts, origins, params, free=free, eps_raw=eps_raw)
        out.append(ResidualFit(f.shape, f.params, left[f.raw], f.segment, f.seed))
    return out
