"""Euclidean clustering as a segmentation baseline."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from ..cluster import euclidean_clusters, relabel_by_size
from ._voxels import check_cloud, check_positive, voxelise

__all__ = ["euclidean_segments"]


def euclidean_segments(
    points: npt.ArrayLike, *, tolerance_m: float = 0.02, voxel_m: float | None = 0.005
) -> npt.NDArray[np.int32]:
    """Segment a cloud into Euclidean clusters (the baseline LCCP is compared with).

    Parameters
    ----------
    points : (N, 3) array_like
        Coordinates in metres; NaN/inf rows are allowed and get -1.
    tolerance_m : float, > 0
        Largest link length inside a segment, metres (PCL's ``ClusterTolerance``).
    voxel_m : float or None
        When given, the cloud is first reduced to voxel centroids of this edge (a point-level
        result is read back through the voxels); None clusters the raw points, which is exact
        but quadratic in the local density.

    Returns
    -------
    (N,) int32
        Segment id per input point, 0..K-1 by decreasing size; -1 for invalid points.
    """
    pts, valid = check_cloud(points)
    tolerance_m = check_positive(tolerance_m, name="tolerance_m")
    out = np.full(pts.shape[0], -1, dtype=np.int32)
    vp = pts[valid]
    if voxel_m is None:
        out[valid] = euclidean_clusters(vp, tolerance_m=tolerance_m)
        return out
    voxel_m = check_positive(voxel_m, name="voxel_m")
    grid = voxelise(vp, voxel_m, radius_m=None)
    vlab = euclidean_clusters(grid.centroids, tolerance_m=tolerance_m)
    out[valid] = vlab[grid.voxel_of_point]
    return relabel_by_size(out)
