"""Surface normals by radius neighbourhoods, oriented towards the sensor(s)."""

from __future__ import annotations

import numpy as np

from ._compiled import kernel, kernel_threads
from ._kdtree import cKDTree
from ._types import Normals, Points

#: Points from which `hybrid_normals` shares its work among threads (below it the threads
#: cost more CPU than they save wall time: 4 400 voxels, 0.02 s on one thread).
PARALLEL_POINTS = 20_000


def hybrid_normals(points: Points, radius_m: float, max_nn: int) -> Normals:
    """Unoriented unit normals of ``points`` from each one's ``max_nn`` nearest points closer
    than ``radius_m``: what open3d's ``estimate_normals(KDTreeSearchParamHybrid(radius_m,
    max_nn))`` returns, bit for bit, computed by :mod:`afford.geometry._normal_kernels` (the
    same KD-tree, covariance and eigensolver) without importing open3d, on every core the
    process may use (`kernel_threads`, as open3d's OpenMP loop) from `PARALLEL_POINTS` points."""
    cloud = np.ascontiguousarray(points, dtype=np.float64).reshape(-1, 3)
    out = np.empty_like(cloud)
    threads = kernel_threads()  # checked on every call: a bad AFFORD_THREADS is an error
    threads = threads if len(cloud) >= PARALLEL_POINTS else 1
    kernel("_normal_kernels").hybrid_normals(cloud, float(radius_m), int(max_nn), out, threads)
    return out


def estimate_normals(
    points: Points,
    *,
    radius_m: float | np.ndarray,
    camera_origins: Points,
    max_nn: int = 40,
    finest: Normals | None = None,
) -> Normals:
    """Unit normals from the covariance of each point's radius neighbourhood.

    Neighbourhoods are chosen by radius, not by count: on dense noisy clouds a fixed count
    shrinks the support until normals are noise (perception lesson 1). ``radius_m`` may be an
    (N,) array, so the radius can grow with the sensor noise and depth quantisation at each
    point's range. Points are grouped by radius (rounded to 5 mm); a group of radius r is
    computed on a cloud voxelised at r / 3 and each point takes the normal of its voxel, which
    keeps large radii cheap (about 30 neighbours whatever the density).

    Each normal points towards the nearest of ``camera_origins`` (the side the sensor saw).
    The normals of one radius are open3d's hybrid search normals (`hybrid_normals`).
    ``finest`` may hold normals already computed for all points at the smallest radius; they
    are reused instead of recomputed.
    """
    from .voxel import voxel_downsample  # local: voxel imports nothing heavy, avoids a cycle

    n = len(points)
    normals = np.zeros((n, 3))
    radii = np.broadcast_to(np.asarray(radius_m, dtype=np.float64), (n,))
    levels = np.maximum(np.round(radii / 0.005) * 0.005, 0.005)
    smallest = float(levels.min()) if n else 0.0
    for r in np.unique(levels):
        sel = np.flatnonzero(levels == r)
        if r == smallest and finest is not None:
            normals[sel] = finest[sel]
            continue
        if r == smallest:
            cloud, pick = points, sel
        else:
            cloud, inverse, _ = voxel_downsample(points, float(r) / 3.0)
            pick = inverse[sel]
        normals[sel] = hybrid_normals(cloud, float(r), max_nn)[pick]
    cams = np.asarray(camera_origins, dtype=np.float64).reshape(-1, 3)
    nearest = (
        cKDTree(cams).query(points, workers=-1)[1] if len(cams) > 1 else np.zeros(n, dtype=np.intp)
    )
    flip = np.einsum("ij,ij->i", normals, cams[nearest] - points) < 0
    normals[flip] *= -1
    return normals
