"""The local map of frame-to-model tracking: the last keyframes (and the last frame) fused in
the world frame, one cloud per pyramid level.

KinectFusion (Newcombe et al. 2011) tracks each frame against a model ray-cast from the whole
TSDF; we keep a sliding window of the latest keyframes instead (as keyframe-window odometry such
as DVO-SLAM, Kerl et al. 2013, does), merged point clouds rather than a volume: cheaper, and
bounded in memory whatever the sequence length. At 3 Hz a new frame often overlaps the previous
frame by half, but the window of keyframes covers much more of what it sees.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import open3d as o3d

from ._registration import _Frame
from .params import OdometryParams


def _merge(
    clouds: list[tuple[o3d.geometry.PointCloud, npt.NDArray[np.float64]]], voxel_m: float
) -> o3d.geometry.PointCloud:
    """Clouds (with normals) moved into the world by their ``T_world_camera``, merged and
    voxel-filtered at ``voxel_m``; normals re-normalised after the voxel average."""
    pts, nrm = [], []
    for c, T in clouds:
        R, t = T[:3, :3], T[:3, 3]
        pts.append(np.asarray(c.points) @ R.T + t)
        nrm.append(np.asarray(c.normals) @ R.T)
    out = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(np.concatenate(pts)))
    out.normals = o3d.utility.Vector3dVector(np.concatenate(nrm))
    out = out.voxel_down_sample(voxel_m)
    n = np.asarray(out.normals)
    norm = np.linalg.norm(n, axis=1, keepdims=True)
    keep = norm[:, 0] > 0.5  # opposite normals in one voxel cancel: no reliable plane there
    n = n[keep] / norm[keep]
    out = out.select_by_index(np.flatnonzero(keep))
    out.normals = o3d.utility.Vector3dVector(np.ascontiguousarray(n))
    return out


class _LocalMap:
    """A pyramid of world-frame clouds from the members (frames with their ``T_world_camera``);
    rebuilt only when the members change."""

    def __init__(self, cfg: OdometryParams) -> None:
        self._cfg = cfg
        self._key: tuple[int, ...] = ()
        self.levels: tuple[o3d.geometry.PointCloud, ...] = ()

    def update(self, members: list[tuple[_Frame, npt.NDArray[np.float64]]]) -> None:
        """Rebuild the map from ``members`` unless it holds those frames already."""
        key = tuple(fr.index for fr, _ in members)
        if key == self._key:
            return
        self._key = key
        n = min(len(fr.levels) for fr, _ in members)
        levels = []
        for k in range(n):  # level k of the map from level k of each frame (coarsest first)
            v = (2.0 ** (n - 1 - k)) * self._cfg.voxel_m
            levels.append(_merge([(fr.levels[len(fr.levels) - n + k], T) for fr, T in members], v))
        self.levels = tuple(levels)
