"""Register and fuse an ``afford.geometry.io.rgbd.RGBDFrames`` folder (what ``afford register`` and
``afford extract`` on an unposed RGB-D folder call)."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import replace

import numpy as np

from ..io.rgbd import RGBDFrames, read_depth
from ..scene import Scene
from .fusion import fuse_tsdf, fuse_voxels
from .odometry import OdometryParams, OdometryResult, rgbd_odometry

__all__ = ["fuse_registered", "register_frames", "subsample_frames"]


def subsample_frames(
    frames: RGBDFrames, *, every: int = 1, max_frames: int | None = None
) -> RGBDFrames:
    """Every ``every``-th frame (then the first ``max_frames``), poses and colours alike."""
    if every < 1:
        raise ValueError(f"every must be >= 1, got {every}")
    sel = list(range(0, len(frames), every))[:max_frames]
    return replace(
        frames,
        depth_paths=tuple(frames.depth_paths[k] for k in sel),
        color_paths=None
        if frames.color_paths is None
        else tuple(frames.color_paths[k] for k in sel),
        poses=None if frames.poses is None else frames.poses[sel],
    )


def _depths(frames: RGBDFrames):
    for p in frames.depth_paths:
        yield read_depth(
            p, depth_scale_m=frames.depth_scale_m, invalid_values=frames.invalid_values
        )


def register_frames(
    frames: RGBDFrames,
    *,
    config: OdometryParams | None = None,
    progress: Callable[[int, int | None], None] | None = None,
) -> OdometryResult:
    """Estimate camera-to-world poses of the frames (any poses in ``frames`` are ignored).

    Depth images are read lazily, one at a time. See :func:`rgbd_odometry` for the result; its
    ``warnings`` name the depth file of each skipped frame.
    """
    return rgbd_odometry(
        _depths(frames),
        frames.intrinsics,
        config=config,
        n_frames=len(frames),
        names=[str(p) for p in frames.depth_paths],
        progress=progress,
    )


def fuse_registered(
    frames: RGBDFrames,
    poses: np.ndarray,
    *,
    voxel_m: float = 0.01,
    tsdf: bool = False,
    progress: Callable[[int, int], None] | None = None,
) -> Scene:
    """Fuse the frames with (estimated) poses: voxel filter or TSDF; NaN poses are left out.

    The returned `Scene` has ``source["path"]`` set to the frames folder and lists the depth files
    used.
    """
    fuse = fuse_tsdf if tsdf else fuse_voxels
    scene = fuse(_depths(frames), poses, frames.intrinsics, voxel_m=voxel_m, progress=progress)
    used = scene.source.get("frames_used", [])
    source = {
        **scene.source,
        "path": str(frames.source.get("path", frames.depth_paths[0].parent)),
        "depth_files": [str(frames.depth_paths[i]) for i in used],  # type: ignore[union-attr]
        "frame": "world = camera of the first tracked frame (poses estimated by afford register)",
    }
    return replace(scene, source=source)
