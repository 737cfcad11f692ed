"""Registration of RGB-D sequences and of cloud pairs (paper Sec. II-A, issue 3).

* :func:`rgbd_odometry` — frame-to-frame / keyframe ICP odometry with a per-frame failure test,
  loop closures by keyframe overlap and pose-graph optimisation; camera-to-world poses.
* :func:`global_register` — FPFH + RANSAC + ICP for two clouds without an initial guess
  (``p_ref = T @ p_src``).
* :func:`fuse_voxels`, :func:`fuse_tsdf` — fuse posed frames into one cloud (a `Scene`).
* :func:`register_frames`, :func:`fuse_registered` — the same on an
  ``afford.geometry.io.rgbd.RGBDFrames`` (``find_frames(folder)``), as ``afford register`` does.
* :mod:`.trajectory` — TUM files (``timestamp tx ty tz qx qy qz qw``, quaternion xyzw), ATE
  after rigid alignment, RPE.

Importing this package imports open3d.
"""

from typing import Any

from ._cloud import RegisterInputError
from .frames import fuse_registered, register_frames, subsample_frames
from .fusion import fuse_tsdf, fuse_voxels, write_ply
from .global_ import GlobalRegistration, global_register
from .odometry import FrameStatus, LoopClosure, OdometryParams, OdometryResult, rgbd_odometry
from .trajectory import (
    AteResult,
    RpeResult,
    TrajectoryFormatError,
    absolute_trajectory_error,
    align_rigid,
    read_tum,
    relative_pose_error,
    rotation_angle_deg,
    write_tum,
)

__all__ = [
    "AteResult",
    "FrameStatus",
    "GlobalRegistration",
    "LoopClosure",
    "OdometryParams",
    "OdometryResult",
    "RegisterInputError",
    "RpeResult",
    "TrajectoryFormatError",
    "absolute_trajectory_error",
    "align_rigid",
    "fuse_registered",
    "fuse_tsdf",
    "fuse_voxels",
    "global_register",
    "read_tum",
    "register_frames",
    "relative_pose_error",
    "rgbd_odometry",
    "rotation_angle_deg",
    "subsample_frames",
    "write_ply",
    "write_tum",
]


def __getattr__(name: str) -> Any:
    if name == "OdometryConfig":  # deprecated: odometry warns and hands out OdometryParams
        from . import odometry

        return getattr(odometry, name)
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
