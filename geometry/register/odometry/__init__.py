"""RGB-D odometry with keyframes, a per-frame failure test, loop closures and a pose graph.

Pipeline (``rgbd_odometry``):

1. Each depth frame is back-projected (every ``stride``-th pixel), voxel-downsampled at
   ``voxel_m`` into an ``icp_levels`` pyramid (voxel ``voxel_m * 2**k``, at most
   ``max_points / 4**k`` points) with radius normals.
2. Tracking, frame-to-model first: the frame is registered by coarse-to-fine point-to-plane ICP
   with a robust kernel (Tukey by default; correspondence distance from ``coarse_distance_m``
   down to ``fine_distance_m``) to the local map, the last ``local_map_keyframes`` keyframes
   and the last frame fused in the world frame (:mod:`.local_map`), from the last pose. When
   that fails the test below or its fitness is under ``fallback_fitness``, ICP also starts from
   the constant-velocity prediction and from a global registration (FPFH + RANSAC) to the last
   frame, and the fittest start that passes wins. Only when no start passes does tracking fall
   back to the steps before issue 14: the frame is registered to the keyframe (accepted with
   fitness >= ``keyframe_min_fitness``), else to the previous tracked frame (from no motion, or
   the last motion if ``constant_velocity``).
3. Failure test per frame: too few valid depth pixels, ICP fitness below ``min_fitness``, inlier
   RMSE above ``max_rmse_m``, or a step larger than ``max_step_translation_m`` /
   ``max_step_rotation_deg`` from the last tracked frame. A frame that fails is retried once by
   global registration (FPFH + RANSAC, :mod:`.global_`) against the previous frame; if it still
   fails it is **skipped**: its pose is NaN, its :class:`FrameStatus` carries the reason and a
   warning line is added to the result. Tracking continues from the last good frame; a skipped
   frame is never bridged by a silent jump (the next frame must pass the same test against the
   last good one).
4. A tracked frame becomes a keyframe when it has moved ``keyframe_translation_m`` /
   ``keyframe_rotation_deg`` from the keyframe, or overlaps it less than
   ``keyframe_min_fitness`` (projective overlap after frame-to-model tracking; the ICP fitness
   otherwise).
5. Loop-closure candidates: pairs of non-consecutive keyframes whose projective overlap (share of
   one keyframe's points that project into the other's depth image within ``overlap_tol_m`` of
   the measured depth, under the current poses; the smaller of both directions) is at least
   ``loop_min_overlap``; per keyframe the ``loop_max_candidates`` oldest are verified by ICP
   (fitness >= ``loop_min_fitness`` plus the failure test) and added as uncertain edges.
6. Pose graph over the keyframes (odometry edges + loop edges, information matrices from the point
   correspondences), optimised with open3d ``global_optimization`` (Levenberg-Marquardt, line
   process pruning of bad loops). Non-keyframe poses follow their keyframe.

At 3 Hz and below, ICP from the last pose can converge to a wrong minimum that still passes the
failure test (kitchen frames 0-240 taken every 30th, one start: a 61 cm step error at fitness 0.53,
19 cm ATE); keeping the fittest of several starts removed it, and at every 40th or 50th frame the
frame-to-frame steps skipped 1-2 of 5-7 frames where this tracks them all. The local map is a
sliding window of keyframes rather than KinectFusion's TSDF model (Newcombe et al. 2011): fused
points, bounded cost. Colour is not used: 7-Scenes colour is not pixel-registered to depth and the
folder gives no colour-to-depth extrinsics, so coloured ICP (Park et al. 2017) would compare the
wrong pixels. Depth alone cannot fix a view of one bare plane (translation along it is
unobservable): such frames drift whatever the starts; they are tracked but get a warning (normal
spread below ``min_normal_spread``).

ICP is the default step: on the 7-Scenes kitchen (``bench/register.py``) it is
several times faster than open3d's ``compute_rgbd_odometry`` (hybrid Jacobian) and both stay far
inside the 5 cm ATE target; ``method="rgbd"`` selects open3d's odometry for that step (failure
test, keyframes and pose graph unchanged). 7-Scenes colour is not pixel-registered to depth; the
hybrid term gets a constant intensity (depth term only) unless ``colors`` are given.

Poses are camera-to-world ``T_world_camera``; the world frame is the camera frame of the first
tracked frame.

Modules: `api` (:func:`rgbd_odometry`), `tracking` (steps 2-4), `local_map` (the fused keyframe
window), `loops` (step 5), `pose_graph` (step 6), `_registration` (frames, ICP, relocalisation,
the failure test, overlap), `params` (:class:`OdometryParams` and the results).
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
