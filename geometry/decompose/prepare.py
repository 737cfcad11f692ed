"""Set-up of the decomposition: the voxel cloud, its normals and thresholds, its segments."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..cluster import grid_components
from ..normals import estimate_normals
from ._fits import _normal_radius, _thresholds
from .params import ExtractParams


@dataclass(frozen=True)
class VoxelNormals:
    """Per voxel: the normals each shape's inlier test uses, and the inlier thresholds.

    ``by_shape`` maps ``"plane"`` to normals from a neighbourhood that grows with range (wide
    enough to average depth quantisation away) and the curved shapes to normals from the
    smallest one (which keeps a pipe's curvature that a wide one would flatten). ``eps_m`` is
    each voxel's inlier distance threshold, ``cos_min`` the cosine of its normal tolerance.
    """

    by_shape: dict[str, np.ndarray]
    eps_m: np.ndarray
    cos_min: np.ndarray


@dataclass(frozen=True)
class VoxelSegments:
    """The segments Algorithm 1 runs on: the id of each voxel (-1: none), the ids that occur
    (ascending) and their sizes in voxels."""

    of_voxel: np.ndarray
    ids: np.ndarray
    sizes: np.ndarray


def voxel_normals(
    vox: np.ndarray, z_vox: np.ndarray, cams: np.ndarray, params: ExtractParams
) -> VoxelNormals:
    """Normals (oriented towards ``cams``) and thresholds of the voxels ``vox`` at ranges
    ``z_vox`` (m)."""
    radius = _normal_radius(z_vox, params)
    nrm_small = estimate_normals(vox, radius_m=radius.min(), camera_origins=cams)
    nrm_wide = estimate_normals(vox, radius_m=radius, camera_origins=cams, finest=nrm_small)
    eps, cos_min = _thresholds(z_vox, params, floor_m=0.4 * params.voxel_m)
    by_shape = {"plane": nrm_wide, "cylinder": nrm_small, "sphere": nrm_small}
    return VoxelNormals(by_shape, eps, cos_min)


def voxel_segments(
    vox: np.ndarray,
    inverse: np.ndarray,
    valid_idx: np.ndarray,
    segments: np.ndarray | None,
    n_points: int,
    params: ExtractParams,
) -> VoxelSegments:
    """The segment of each voxel: from ``segments`` (one id per input point, of ``n_points``;
    the first valid point of each voxel decides) or, without them, the Euclidean connected
    components of the voxel cloud. ``inverse`` maps each valid point to its voxel and
    ``valid_idx`` each valid point to its input index."""
    if segments is not None:
        segments = np.asarray(segments)
        if segments.shape != (n_points,):
            raise ValueError(f"segments: expected {n_points} entries, got {segments.shape}")
        seg_vox = np.full(len(vox), -1, dtype=np.int64)
        seg_vox[inverse[::-1]] = segments[valid_idx][::-1]  # first point of each voxel decides
    else:
        seg_vox = grid_components(
            vox, cell_m=params.cluster_tolerance_m, min_points=params.tau_min
        ).astype(np.int64)
    ids, sizes = np.unique(seg_vox[seg_vox >= 0], return_counts=True)
    return VoxelSegments(seg_vox, ids, sizes)
