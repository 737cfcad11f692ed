"""Part-based segmentation of point clouds (paper Sec. II-A): LCCP on supervoxels, and baselines.

`lccp` is the segmentation S = {s_1..s_n} that Algorithm 1 runs on, one segment at a time::

    segments = lccp(scene.points, camera_origins=scene.camera_origins)   # (N,) int32, -1 invalid

`supervoxels` / `supervoxel_patches` are its over-segmentation stage; `euclidean_segments` is
the plain Euclidean-clustering baseline; `afford.geometry.segment.metrics` scores a
segmentation against per-point ground truth (mOSD labels).
"""

from ._euclidean import euclidean_segments
from ._lccp import LccpParams, convex_edges, lccp, lccp_patches
from ._supervoxels import Patches, supervoxel_patches, supervoxels
from ._voxels import SegmentInputError

__all__ = [
    "LccpParams",
    "Patches",
    "SegmentInputError",
    "convex_edges",
    "euclidean_segments",
    "lccp",
    "lccp_patches",
    "supervoxel_patches",
    "supervoxels",
]
