"""Voxel-grid downsampling that keeps the map back to the input points."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ._types import Points


def voxel_downsample(
    points: Points, voxel_m: float
) -> tuple[Points, npt.NDArray[np.intp], npt.NDArray[np.int64]]:
    """Average the points of each occupied voxel.

    Returns
    -------
    centroids : (V, 3) float64
        Mean of the points in each voxel.
    inverse : (N,) intp
        Voxel index of every input point (``centroids[inverse]`` is each point's voxel).
    counts : (V,) int64
        Points per voxel.
    """
    if voxel_m <= 0:
        raise ValueError(f"voxel_m must be > 0, got {voxel_m}")
    keys = np.floor((points - points.min(axis=0)) / voxel_m).astype(np.int64)
    dims = keys.max(axis=0) + 1
    flat = (keys[:, 0] * dims[1] + keys[:, 1]) * dims[2] + keys[:, 2]
    # sort-based unique: numpy's np.unique(return_inverse=True) is several times slower here
    order = np.argsort(flat, kind="stable")
    sorted_keys = flat[order]
    first = np.r_[True, sorted_keys[1:] != sorted_keys[:-1]]
    group = np.cumsum(first) - 1
    inverse = np.zeros(len(flat), dtype=np.intp)
    inverse[order] = group
    counts = np.bincount(group).astype(np.int64)
    sums = np.zeros((len(counts), 3))
    for axis in range(3):
        sums[:, axis] = np.bincount(inverse, weights=points[:, axis], minlength=len(counts))
    return sums / counts[:, None], inverse, counts
