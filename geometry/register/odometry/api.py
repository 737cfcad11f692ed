"""`rgbd_odometry`: tracking, loop closure and the pose graph run in order, each timed."""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence

import numpy as np
import numpy.typing as npt
import open3d as o3d

from .._cloud import CameraModel, RegisterInputError, check_depth
from .loops import _loop_closures
from .params import LoopClosure, OdometryParams, OdometryResult
from .pose_graph import _optimise, _optimised_poses
from .tracking import _Tracking


def rgbd_odometry(
    depths: Iterable[npt.ArrayLike],
    camera: CameraModel,
    *,
    config: OdometryParams | None = None,
    colors: Sequence[npt.ArrayLike | None] | None = None,
    n_frames: int | None = None,
    names: Sequence[str] | None = None,
    progress: Callable[[int, int | None], None] | None = None,
) -> OdometryResult:
    """Estimate camera-to-world poses of an RGB-D sequence (see the package docstring).

    Parameters
    ----------
    depths : iterable of (H, W) float arrays
        Depth in metres, NaN (or <= 0) where invalid, in sequence order; consumed once, so a
        generator that reads files lazily keeps memory flat.
    camera : Intrinsics-like
        ``fx, fy, cx, cy, width, height`` of the depth camera (pixels); every frame must be
        ``height x width``.
    config : OdometryParams, optional
    colors : sequence of (H, W, 3) uint8, optional
        Only used by ``method="rgbd"`` (intensity term); must be pixel-registered to depth.
    n_frames : int, optional
        Total, for progress reports.
    names : sequence of str, optional
        Per-frame names (file paths) used in warnings and errors.
    progress : callable(done, total), optional
        Called after each frame.

    Returns
    -------
    OdometryResult

    Raises
    ------
    RegisterInputError
        A frame whose size differs from the intrinsics, a non-float depth, or an empty sequence.
    """
    cfg = config or OdometryParams()
    t0 = time.perf_counter()
    min_valid = cfg.min_valid_fraction * camera.width * camera.height
    track = _Tracking(camera, cfg)

    def name(i: int) -> str:
        return names[i] if names is not None and i < len(names) else f"frame {i}"

    with o3d.utility.VerbosityContextManager(o3d.utility.VerbosityLevel.Error):
        for i, depth_in in enumerate(depths):
            depth = check_depth(depth_in, camera, name=name(i))
            color = None
            if (
                colors is not None
                and cfg.method == "rgbd"
                and i < len(colors)
                and colors[i] is not None
            ):
                color = np.asarray(colors[i])
            track.add(i, depth, color, name(i), min_valid)
            if progress:
                progress(i + 1, n_frames)
        t_track = time.perf_counter()

        if not track.status:
            raise RegisterInputError("no depth frames given")
        poses_odo = np.array(track.poses, dtype=np.float64)

        loops: list[LoopClosure] = []
        if cfg.loop_closure and len(track.kf_ids) > 2:
            loops = _loop_closures(track.kf_ids, track.frames, track.kf_pose, camera, cfg)
        t_loops = time.perf_counter()

        if loops:
            kf_opt = _optimise(
                track.kf_ids, track.kf_pose, track.odo_edges, loops, track.frames, cfg
            )
            out = _optimised_poses(poses_odo, track.rel_to_kf, kf_opt)
        else:
            out = poses_odo.copy()
        t_opt = time.perf_counter()

    return OdometryResult(
        poses=out,
        status=tuple(track.status),
        keyframes=tuple(track.kf_ids),
        loop_closures=tuple(loops),
        warnings=tuple(track.warnings),
        poses_odometry=poses_odo,
        wall_s={
            "tracking": t_track - t0,
            "loops": t_loops - t_track,
            "optimisation": t_opt - t_loops,
            "total": t_opt - t0,
        },
    )
