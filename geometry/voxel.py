"""Voxel-grid downsampling that keeps the map back to the input points."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ._types import Points


def voxel_keys(
    points: Points, voxel_m: float, *, pad: int = 0
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.int64]]:
    """One int64 key per point naming its voxel, and the grid dimensions.

    The grid starts at the cloud's minimum corner, shifted by ``pad`` cells so that neighbour
    offsets of up to ``pad`` stay inside it. Raises ValueError for a non-positive size or a
    grid too fine to number in 63 bits.
    """
    if not voxel_m > 0:
        raise ValueError(f"voxel_m must be > 0, got {voxel_m}")
    q = points - column_min(points)
    q /= voxel_m
    ijk = np.floor(q, out=q).astype(np.int64)
    ijk += pad
    dims = column_max(ijk) + 1 + pad
    if float(dims[0]) * float(dims[1]) * float(dims[2]) > 2.0**62:
        span = (points.max(axis=0) - points.min(axis=0)).round(3).tolist()
        raise ValueError(f"voxel size {voxel_m} m is too small for a cloud spanning {span} m")
    return (ijk[:, 0] * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2], dims


def column_min(a: np.ndarray) -> np.ndarray:
    """``a.min(axis=0)`` of an (N, D) array, column by column: the same values (a minimum is
    exact), and several times faster than numpy's reduction over the long axis of a C array."""
    return np.array([a[:, j].min() for j in range(a.shape[1])])


def column_max(a: np.ndarray) -> np.ndarray:
    """``a.max(axis=0)`` of an (N, D) array, column by column (see `column_min`)."""
    return np.array([a[:, j].max() for j in range(a.shape[1])])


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
    flat, _ = voxel_keys(points, voxel_m)
    _, inverse, counts = group_keys(flat)
    sums = np.zeros((len(counts), 3))
    for axis in range(3):
        sums[:, axis] = np.bincount(inverse, weights=points[:, axis], minlength=len(counts))
    return sums / counts[:, None], inverse, counts


def stable_groups(
    keys: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.intp], npt.NDArray[np.intp], npt.NDArray[np.int64]]:
    """``order`` (a stable argsort of ``keys``: equal keys keep input order), the start of
    each group of equal keys in it and the group sizes: the members of group ``g`` are
    ``order[starts[g] : starts[g] + counts[g]]``, its first input index ``order[starts[g]]``."""
    order = np.argsort(keys, kind="stable")
    sk = keys[order]
    head = np.ones(len(sk), dtype=bool)
    head[1:] = sk[1:] != sk[:-1]
    starts = np.flatnonzero(head)
    counts = np.diff(np.append(starts, len(sk))).astype(np.int64)
    return order, starts, counts


def group_keys(
    keys: npt.NDArray[np.int64],
) -> tuple[npt.NDArray[np.int64], npt.NDArray[np.intp], npt.NDArray[np.int64]]:
    """Sorted distinct ``keys``, the group index of each key and the group sizes.

    Same as ``numpy.unique(keys, return_inverse=True, return_counts=True)``, written out with
    one argsort: numpy 2.x's hash-based ``unique`` is orders of magnitude slower on large
    int64 codes.
    """
    order = np.argsort(keys)  # the grouping does not depend on the order of equal keys
    sk = keys[order]
    head = np.ones(len(sk), dtype=bool)
    head[1:] = sk[1:] != sk[:-1]
    inverse = np.zeros(len(keys), dtype=np.intp)
    inverse[order] = np.cumsum(head) - 1
    starts = np.flatnonzero(head)
    counts = np.diff(np.append(starts, len(sk))).astype(np.int64)
    return sk[head], inverse, counts
