"""Euclidean clustering: connected components of the "closer than ``tolerance_m``" graph.

This is the clustering step of Algorithm 1 (Kaiser et al. 2015) and PCL's
``EuclideanClusterExtraction`` (Rusu 2009): two points belong to one cluster when a chain of
points joins them with every link shorter than the tolerance.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ._compiled import kernel
from ._kdtree import cKDTree
from ._types import Points
from .components import connected_components
from .voxel import group_keys, stable_groups, voxel_keys

_kernels = kernel("_cluster_kernels")


def euclidean_clusters(
    points: Points, *, tolerance_m: float, min_points: int = 1
) -> npt.NDArray[np.int32]:
    """Label each point with its Euclidean cluster.

    Parameters
    ----------
    points : (N, 3) float64
        Coordinates in metres.
    tolerance_m : float, > 0
        Largest link length inside a cluster, metres.
    min_points : int, >= 1
        Clusters with fewer points are labelled -1.

    Returns
    -------
    (N,) int32
        Cluster ids 0..K-1, ordered by decreasing size; -1 for points of clusters below
        ``min_points``.
    """
    if tolerance_m <= 0:
        raise ValueError(f"tolerance_m must be > 0, got {tolerance_m}")
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int32)
    return relabel_by_size(radius_components(points, tolerance_m), min_points=min_points)


def radius_components(points: Points, r: float) -> npt.NDArray[np.intp]:
    """(N,) component of each point in the graph of pairs at most ``r`` apart, numbered as
    `afford.geometry.components.connected_components` numbers them (by smallest point).

    The compiled kernel (`afford.geometry._cluster_kernels.radius_components`) buckets the
    points in a grid of cells just under r/√3 (the points of one cell are closer than r) and
    compares the points of two cells up to 2 apart only while those cells are in different
    components: the components of the pairs `cKDTree.query_pairs` lists, without listing them
    (on dense surfaces most pairs join points already joined).
    """
    pts = np.ascontiguousarray(points, dtype=np.float64)
    n = len(pts)
    side = r / np.sqrt(3.0) * (1.0 - 1e-9)  # rounding of the cell index: stay below r/√3
    try:
        flat, dims = voxel_keys(pts, side, pad=2)
    except ValueError:  # a grid too fine to number: the pairs of a KD-tree
        pairs = cKDTree(pts).query_pairs(r, output_type="ndarray")
        return connected_components(n, pairs[:, 0], pairs[:, 1])
    order, heads, _ = stable_groups(flat)
    starts = np.append(heads, n).astype(np.intp)
    labels = np.empty(n, dtype=np.intp)
    _kernels.radius_components(pts, order.astype(np.intp), flat[order[heads]], starts,
                               dims.astype(np.int64), side, float(r),
                               np.empty(n, dtype=np.intp), labels)  # fmt: skip
    return labels


def relabel_by_size(labels: npt.ArrayLike, *, min_points: int = 1) -> npt.NDArray[np.int32]:
    """Renumber non-negative labels 0..K-1 by decreasing count; small or negative ones become -1."""
    labels = np.asarray(labels)
    out = np.full(labels.shape, -1, dtype=np.int32)
    keep = labels >= 0
    if not keep.any():
        return out
    _, inverse, counts = np.unique(labels[keep], return_inverse=True, return_counts=True)
    order = np.argsort(-counts, kind="stable")
    rank = np.zeros_like(order)
    rank[order] = np.arange(len(order))
    new = np.where(counts[inverse] >= min_points, rank[inverse], -1)
    out[keep] = new
    return out


def grid_components(points: Points, *, cell_m: float, min_points: int = 1) -> npt.NDArray[np.int32]:
    """Connected components of occupied grid cells (26-neighbourhood), labelled per point.

    A fast stand-in for :func:`euclidean_clusters` on large clouds: with ``cell_m`` equal to the
    tolerance, two points closer than it always share a component (their cells touch), but
    points up to 2·√3·``cell_m`` apart may too. Use it where joining a little more is harmless,
    such as the initial segment set that Algorithm 1 splits further.

    Returns (N,) int32 component ids ordered by decreasing size, -1 below ``min_points``.
    """
    if cell_m <= 0:
        raise ValueError(f"cell_m must be > 0, got {cell_m}")
    n = len(points)
    if n == 0:
        return np.zeros(0, dtype=np.int32)
    flat, dims = voxel_keys(points, cell_m, pad=1)
    cells, inverse, _ = group_keys(flat)
    coords = np.stack(
        [cells // (dims[1] * dims[2]), (cells // dims[2]) % dims[1], cells % dims[2]], 1
    )
    rows, cols = [], []
    for dx in (-1, 0, 1):
        for dy in (-1, 0, 1):
            for dz in (-1, 0, 1):
                if (dx, dy, dz) <= (0, 0, 0):  # each unordered pair of cells once
                    continue
                nb = (
                    ((coords[:, 0] + dx) * dims[1] + coords[:, 1] + dy) * dims[2]
                    + coords[:, 2]
                    + dz
                )
                pos = np.searchsorted(cells, nb)
                hit = (pos < len(cells)) & (cells[np.minimum(pos, len(cells) - 1)] == nb)
                rows.append(np.flatnonzero(hit))
                cols.append(pos[hit])
    comp = connected_components(len(cells), np.concatenate(rows), np.concatenate(cols))
    return relabel_by_size(comp[inverse.reshape(-1)], min_points=min_points)
