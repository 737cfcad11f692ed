"""RGB-D odometry with keyframes, a per-frame failure test, loop closures and a pose graph.

Pipeline (``rgbd_odometry``):

1. Each depth frame is back-projected (every ``stride``-th pixel), voxel-downsampled at
   ``voxel_m`` (and ``2 voxel_m`` for the coarse level, at most ``max_points``) with radius
   normals.
2. Tracking. When the current keyframe is not the previous frame, the frame is first registered to
   the keyframe by coarse-to-fine point-to-plane ICP from the previous pose (least drift while the
   camera lingers); that is accepted only with fitness >= ``keyframe_min_fitness`` and passing the
   failure test. Otherwise the frame is registered to the previous tracked frame (frame-to-frame
   odometry; from no motion, or the last motion if ``constant_velocity``).
3. Failure test per frame: too few valid depth pixels, ICP fitness below ``min_fitness``, inlier
   RMSE above ``max_rmse_m``, or a step larger than ``max_step_translation_m`` /
   ``max_step_rotation_deg`` from the last tracked frame. A frame that fails is retried once by
   global registration (FPFH + RANSAC, :mod:`.global_`) against the previous frame; if it still
   fails it is **skipped**: its pose is NaN, its :class:`FrameStatus` carries the reason and a
   warning line is added to the result. Tracking continues from the last good frame; a skipped
   frame is never bridged by a silent jump (the next frame must pass the same test against the
   last good one).
4. A tracked frame becomes a keyframe when it has moved ``keyframe_translation_m`` /
   ``keyframe_rotation_deg`` from the keyframe or was not tracked against it.
5. Loop-closure candidates: pairs of non-consecutive keyframes whose projective overlap (share of
   one keyframe's points that project into the other's depth image within ``overlap_tol_m`` of
   the measured depth, under the current poses; the smaller of both directions) is at least
   ``loop_min_overlap``; per keyframe the ``loop_max_candidates`` oldest are verified by ICP
   (fitness >= ``loop_min_fitness`` plus the failure test) and added as uncertain edges.
6. Pose graph over the keyframes (odometry edges + loop edges, information matrices from the point
   correspondences), optimised with open3d ``global_optimization`` (Levenberg-Marquardt, line
   process pruning of bad loops). Non-keyframe poses follow their keyframe.

ICP is the default frame-to-frame step: on the 7-Scenes kitchen (``bench/register.py``) it is
several times faster than open3d's ``compute_rgbd_odometry`` (hybrid Jacobian) and both stay far
inside the 5 cm ATE target; ``method="rgbd"`` selects open3d's odometry for that step (failure
test, keyframes and pose graph unchanged). 7-Scenes colour is not pixel-registered to depth; the
hybrid term gets a constant intensity (depth term only) unless ``colors`` are given.

Poses are camera-to-world ``T_world_camera``; the world frame is the camera frame of the first
tracked frame.

Modules: `api` (:func:`rgbd_odometry`), `tracking` (steps 2-4), `loops` (step 5), `pose_graph`
(step 6), `_registration` (frames, ICP, relocalisation, the failure test, overlap), `params`
(:class:`OdometryParams` and the results).
"""

from __future__ import annotations

import warnings
from typing import Any

from .api import rgbd_odometry
from .params import FrameStatus, LoopClosure, OdometryParams, OdometryResult

__all__ = ["FrameStatus", "LoopClosure", "OdometryParams", "OdometryResult", "rgbd_odometry"]


def __getattr__(name: str) -> Any:
    if name == "OdometryConfig":  # the name before OdometryParams (geometry's one convention)
        warnings.warn(
            "OdometryConfig is deprecated; use OdometryParams", DeprecationWarning, stacklevel=2
        )
        return OdometryParams
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
