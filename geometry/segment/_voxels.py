"""Voxel grid shared by the segmentation stages: voxel centroids, 26-adjacency, oriented normals.

Everything downstream (supervoxels, the LCCP patch graph) works on voxels, never on points; the
per-point result is read back through ``VoxelGrid.voxel_of_point`` at the very end.
"""

from __future__ import annotations

import itertools
import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from afford.errors import AffordError
from scipy.sparse import coo_matrix
from scipy.spatial import cKDTree

from .._types import Mask, Points
from ..voxel import group_keys


class SegmentInputError(AffordError):
    """Bad input to a segmentation function; the message names the argument and the problem."""


# The 13 "forward" offsets of the 26-neighbourhood: each undirected voxel pair is found once.
_HALF_26 = np.array(
    [
        (dx, dy, dz)
        for dx in (-1, 0, 1)
        for dy in (-1, 0, 1)
        for dz in (-1, 0, 1)
        if (dx, dy, dz) > (0, 0, 0)
    ],
    dtype=np.int64,
)


def in_row_chunks(func, n: int, *, min_rows: int = 200_000) -> list:
    """``[func(lo, hi), ...]`` over contiguous row ranges covering 0..n, on up to two threads.

    numpy releases the GIL in element-wise work, so the second core of the target machine is
    used; results do not depend on the split (each row is computed alone).
    """
    n_chunks = 1 if n < min_rows else min(2, os.cpu_count() or 1)
    bounds = np.linspace(0, n, n_chunks + 1).astype(int)
    ranges = list(itertools.pairwise(bounds))
    if n_chunks == 1:
        return [func(int(lo), int(hi)) for lo, hi in ranges]
    with ThreadPoolExecutor(n_chunks) as pool:
        return list(pool.map(lambda r: func(int(r[0]), int(r[1])), ranges))


def check_cloud(points: npt.ArrayLike, *, name: str = "points") -> tuple[Points, Mask]:
    """Return ``points`` as (N, 3) float64 and its mask of finite rows (NaN rows are accepted).

    Raises
    ------
    SegmentInputError
        When the array is not (N, 3) numeric, or has no finite row.
    """
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise SegmentInputError(f"{name}: not a numeric array ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise SegmentInputError(f"{name}: expected an (N, 3) array, got shape {arr.shape}")
    valid = np.isfinite(arr).all(axis=1)
    if not valid.any():
        raise SegmentInputError(f"{name}: none of the {arr.shape[0]} points is finite")
    return np.ascontiguousarray(arr), valid


def check_per_point(
    values: npt.ArrayLike | None, n: int, *, name: str, width: int = 3
) -> npt.NDArray[np.float64] | None:
    """Return an optional per-point (n, width) array as float64, or raise SegmentInputError."""
    if values is None:
        return None
    try:
        arr = np.asarray(values, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise SegmentInputError(f"{name}: not a numeric array ({exc})") from None
    if arr.shape != (n, width):
        raise SegmentInputError(f"{name}: expected shape ({n}, {width}), got {arr.shape}")
    return arr


def check_positive(value: float, *, name: str) -> float:
    """Return ``value`` as float when finite and > 0, else raise SegmentInputError."""
    v = float(value)
    if not np.isfinite(v) or v <= 0:
        raise SegmentInputError(f"{name}: must be a finite number > 0, got {value!r}")
    return v


def unique_pairs(pairs: npt.NDArray[np.intp], n: int) -> npt.NDArray[np.intp]:
    """Undirected pairs of ids in 0..n-1 -> sorted distinct ``(min, max)`` rows with min != max."""
    if len(pairs) == 0:
        return np.zeros((0, 2), dtype=np.intp)
    lo = np.minimum(pairs[:, 0], pairs[:, 1]).astype(np.int64)
    hi = np.maximum(pairs[:, 0], pairs[:, 1]).astype(np.int64)
    code = np.sort((lo * n + hi)[lo != hi])
    if len(code) == 0:
        return np.zeros((0, 2), dtype=np.intp)
    keep = np.ones(len(code), dtype=bool)
    keep[1:] = code[1:] != code[:-1]
    code = code[keep]
    return np.stack([code // n, code % n], axis=1).astype(np.intp)


@dataclass(frozen=True, eq=False)
class VoxelGrid:
    """Occupied voxels of a cloud and their neighbourhood graph.

    Attributes
    ----------
    voxel_m : float
        Edge length of a voxel, metres.
    radius_m : float
        Neighbourhood radius: voxels whose centroids are closer are adjacent.
    voxel_of_point : (n,) intp
        Voxel index of each point given to `voxelise` (the valid points, in order).
    centroids : (V, 3) float64
        Mean of the points in each voxel, metres.
    counts : (V,) int64
        Points per voxel.
    edges : (E, 2) intp
        Pairs ``(i, j)``, ``i < j``, of adjacent voxels, each pair once.
    tree : scipy.spatial.cKDTree
        KD-tree of ``centroids``.
    """

    voxel_m: float
    radius_m: float
    voxel_of_point: npt.NDArray[np.intp]
    centroids: Points
    counts: npt.NDArray[np.int64]
    edges: npt.NDArray[np.intp]
    tree: cKDTree

    @property
    def n_voxels(self) -> int:
        """Number of occupied voxels."""
        return int(self.centroids.shape[0])

    def mean(self, values: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
        """Per-voxel mean of per-point ``values`` (n, k) -> (V, k)."""
        out = np.zeros((self.n_voxels, values.shape[1]))
        for d in range(values.shape[1]):
            out[:, d] = np.bincount(
                self.voxel_of_point, weights=values[:, d], minlength=self.n_voxels
            )
        return out / self.counts[:, None]


def voxelise(points: Points, voxel_m: float, *, radius_m: float | None) -> VoxelGrid:
    """Bin finite (n, 3) points into cubic voxels of edge ``voxel_m``; link voxels whose
    centroids are closer than ``radius_m``.

    A radius (rather than the 26 touching cells) bridges the empty voxel layers that depth
    quantisation leaves between the strips of a far, oblique surface; ``radius_m`` of about
    ``2 * voxel_m`` or more also includes every face- and edge-touching voxel of a dense surface.
    ``radius_m=None`` skips the graph (``edges`` is empty).
    The grid is anchored at the cloud's minimum corner.
    """
    origin = points.min(axis=0)
    ijk = np.floor((points - origin) / voxel_m).astype(np.int64)
    dims = ijk.max(axis=0) + 1
    if float(dims[0]) * float(dims[1]) * float(dims[2]) > 2.0**62:
        raise SegmentInputError(
            f"voxel_m: {voxel_m} m is too small for a cloud spanning "
            f"{(points.max(axis=0) - origin).round(3).tolist()} m"
        )
    packed = (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2]
    _, inverse, counts = group_keys(packed)
    n_vox = len(counts)
    centroids = np.zeros((n_vox, 3))
    local = points - origin
    for d in range(3):
        centroids[:, d] = np.bincount(inverse, weights=local[:, d], minlength=n_vox)
    centroids = centroids / counts[:, None] + origin
    tree = cKDTree(centroids, balanced_tree=False)  # sliding-midpoint: faster to build here
    if radius_m is None:  # no neighbourhood graph wanted
        edges = np.zeros((0, 2), dtype=np.intp)
        radius_m = 0.0
    else:
        edges = tree.query_pairs(radius_m, output_type="ndarray").astype(np.intp).reshape(-1, 2)
    return VoxelGrid(float(voxel_m), float(radius_m), inverse, centroids, counts, edges, tree)


def view_vectors(positions: Points, camera_origins: Points) -> npt.NDArray[np.float64]:
    """Vectors from each position to the nearest of the (F, 3) camera origins."""
    if len(camera_origins) == 1:
        return camera_origins[0] - positions
    _, nearest = cKDTree(camera_origins).query(positions, workers=-1)
    return camera_origins[nearest] - positions


def orient_towards(
    positions: Points, normals: npt.NDArray[np.float64], camera_origins: Points
) -> npt.NDArray[np.float64]:
    """Flip each normal to point towards the nearest of the (F, 3) camera origins."""
    view = view_vectors(positions, camera_origins)
    flip = np.einsum("ij,ij->i", normals, view) < 0
    out = normals.copy()
    out[flip] *= -1.0
    return out


def smallest_eigenvectors(cov: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Unit eigenvectors of the smallest eigenvalue of (K, 3, 3) symmetric matrices."""
    return smallest_eigenvectors_sym(
        cov[:, 0, 0], cov[:, 0, 1], cov[:, 0, 2], cov[:, 1, 1], cov[:, 1, 2], cov[:, 2, 2]
    )


def smallest_eigenvectors_sym(
    xx: np.ndarray, xy: np.ndarray, xz: np.ndarray, yy: np.ndarray, yz: np.ndarray, zz: np.ndarray
) -> npt.NDArray[np.float64]:
    """Smallest-eigenvalue unit eigenvectors of symmetric 3x3 matrices given by their six
    distinct entries (each (K,)).

    Closed form on flat arrays: the trigonometric solution for the eigenvalue, then the largest
    cross product of two rows of ``A - lambda I``; an order of magnitude faster than batched
    ``numpy.linalg.eigh``. A zero vector marks a matrix with no defined direction.
    """
    scale = np.maximum(xx + yy + zz, 1e-300)
    a, b, c = xx / scale, xy / scale, xz / scale
    d, e, f = yy / scale, yz / scale, zz / scale
    q = (a + d + f) / 3.0
    aq, dq, fq = a - q, d - q, f - q
    p = np.sqrt(
        np.maximum((aq * aq + dq * dq + fq * fq + 2.0 * (b * b + c * c + e * e)) / 6.0, 1e-30)
    )
    # det((A - qI) / p) / 2
    det = aq * (dq * fq - e * e) - b * (b * fq - e * c) + c * (b * e - dq * c)
    r = np.clip(det / (2.0 * p**3), -1.0, 1.0)
    lam = q + 2.0 * p * np.cos(np.arccos(r) / 3.0 + 2.0 * np.pi / 3.0)  # the smallest root
    a_l, d_l, f_l = a - lam, d - lam, f - lam
    # rows r0 = (a_l, b, c), r1 = (b, d_l, e), r2 = (c, e, f_l); their pairwise cross products
    c01 = np.stack([b * e - c * d_l, c * b - a_l * e, a_l * d_l - b * b], axis=1)
    c02 = np.stack([b * f_l - c * e, c * c - a_l * f_l, a_l * e - b * c], axis=1)
    c12 = np.stack([d_l * f_l - e * e, e * c - b * f_l, b * e - d_l * c], axis=1)
    n01 = np.einsum("ij,ij->i", c01, c01)
    n02 = np.einsum("ij,ij->i", c02, c02)
    n12 = np.einsum("ij,ij->i", c12, c12)
    v = np.where((n01 >= n02)[:, None], c01, c02)
    nv = np.maximum(n01, n02)
    v = np.where((n12 > nv)[:, None], c12, v)
    nv = np.sqrt(np.maximum(nv, n12))
    ok = nv > 1e-10
    out = np.zeros_like(v)
    out[ok] = v[ok] / nv[ok, None]
    return out


def neighbour_sums(edges: npt.NDArray[np.intp], values: np.ndarray) -> np.ndarray:
    """For each node, the sum of ``values`` (n, k) over its neighbours in the undirected graph
    ``edges`` (each pair once). COO products, no format conversion: ~5x faster than building
    the symmetric CSR matrix."""
    n = values.shape[0]
    a = coo_matrix((np.ones(len(edges)), (edges[:, 0], edges[:, 1])), shape=(n, n))
    return a @ values + a.T @ values


MIN_NORMAL_VOXELS = 5
"""A voxel normal is fitted to at least this many voxel centroids (itself included)."""


def voxel_normals(
    grid: VoxelGrid, *, camera_origins: Points
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.bool_]]:
    """Unit voxel normals from the covariance of each voxel's centroid and its neighbours'.

    The neighbourhood is the grid's radius graph (perception lesson 1: by radius, not by
    count); voxel centroids rather than raw points make every surface patch weigh the same
    whatever the sampling density. Normals are oriented towards the nearest camera origin.

    Returns
    -------
    normals : (V, 3) float64
    reliable : (V, 3) bool
        False for voxels with fewer than `MIN_NORMAL_VOXELS` - 1 neighbours (sparse far
        surfaces, flying pixels): their normal is the direction to the nearest camera, a
        placeholder that must not decide convexity.
    """
    c = grid.centroids
    n_vox = grid.n_voxels
    local = c - c.mean(axis=0)  # moments about a nearby origin keep the cancellation small
    quad = np.stack(
        [local[:, a] * local[:, b] for a, b in ((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2))],
        axis=1,
    )
    feats = np.concatenate([np.ones((n_vox, 1)), local, quad], axis=1)  # (V, 10)
    sums = neighbour_sums(grid.edges, feats) + feats  # neighbours and the voxel itself
    cnt = sums[:, 0]
    mean = sums[:, 1:4] / cnt[:, None]
    second = sums[:, 4:] / cnt[:, None]
    cov = [
        second[:, k] - mean[:, a] * mean[:, b]
        for k, (a, b) in enumerate(((0, 0), (0, 1), (0, 2), (1, 1), (1, 2), (2, 2)))
    ]
    normals = np.concatenate(
        in_row_chunks(lambda lo, hi: smallest_eigenvectors_sym(*(x[lo:hi] for x in cov)), n_vox)
    )
    view = view_vectors(c, camera_origins)
    bad = (cnt < MIN_NORMAL_VOXELS) | ~(np.linalg.norm(normals, axis=1) > 0.5)
    if bad.any():
        v = view[bad]
        normals[bad] = v / np.maximum(np.linalg.norm(v, axis=1), 1e-12)[:, None]
    flip = np.einsum("ij,ij->i", normals, view) < 0
    normals[flip] *= -1.0
    return normals, ~bad
