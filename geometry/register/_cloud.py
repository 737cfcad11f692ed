"""Small shared helpers: depth back-projection to open3d clouds, pose algebra, errors."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
import open3d as o3d
from afford.errors import AffordError

from ..io.rgbd import Intrinsics as CameraModel  # the one pinhole model of the package

__all__ = ["CameraModel", "RegisterInputError", "depth_points", "to_o3d"]


class RegisterInputError(AffordError):
    """Bad input to registration (frame size, intrinsics, cloud file); one line naming what."""


def check_depth(depth: npt.ArrayLike, camera: CameraModel, *, name: str) -> npt.NDArray[np.float32]:
    """Return the depth as float32 metres, NaN where invalid; else raise RegisterInputError."""
    d = np.asarray(depth)
    want = (int(camera.height), int(camera.width))
    if d.ndim != 2 or d.shape != want:
        raise RegisterInputError(
            f"{name}: depth image is {d.shape[1] if d.ndim == 2 else '?'}x"
            f"{d.shape[0] if d.ndim >= 1 else '?'} (WxH) but the intrinsics say {want[1]}x{want[0]}"
        )
    if not np.issubdtype(d.dtype, np.floating):
        raise RegisterInputError(
            f"{name}: depth must be float metres (got {d.dtype}); convert first"
        )
    d = d.astype(np.float32, copy=True)
    d[~(d > 0)] = np.nan  # NaN, 0 and negatives are invalid
    return d


def depth_points(
    depth_m: npt.NDArray[np.float32],
    camera: CameraModel,
    *,
    stride: int = 1,
    depth_min_m: float = 0.0,
    depth_max_m: float = np.inf,
) -> npt.NDArray[np.float64]:
    """Back-project the valid pixels of a depth image (every ``stride``-th row/column).

    Returns (M, 3) float64 points in the camera optical frame (x right, y down, z forward), metres.
    """
    d = depth_m[::stride, ::stride]
    v, u = np.nonzero((d > depth_min_m) & (d < depth_max_m))
    z = d[v, u].astype(np.float64)
    u = u * stride
    v = v * stride
    x = (u - camera.cx) * z / camera.fx
    y = (v - camera.cy) * z / camera.fy
    return np.ascontiguousarray(np.column_stack([x, y, z]))


def to_o3d(points: npt.NDArray[np.float64]) -> o3d.geometry.PointCloud:
    """Wrap (N, 3) float64 points as an open3d cloud (one conversion at the boundary)."""
    return o3d.geometry.PointCloud(
        o3d.utility.Vector3dVector(np.ascontiguousarray(points, np.float64))
    )


def inv_T(T: npt.NDArray[np.float64]) -> npt.NDArray[np.float64]:
    """Inverse of one rigid 4x4 transform."""
    out = np.eye(4)
    R = T[:3, :3]
    out[:3, :3] = R.T
    out[:3, 3] = -R.T @ T[:3, 3]
    return out


def motion(T: npt.NDArray[np.float64]) -> tuple[float, float]:
    """(translation m, rotation deg) of a rigid 4x4 transform."""
    c = (np.trace(T[:3, :3]) - 1.0) / 2.0
    return float(np.linalg.norm(T[:3, 3])), float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))
