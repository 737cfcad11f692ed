"""Tracking: each frame registered to the keyframe or to the previous frame, checked, and made a
keyframe when it has moved far enough (steps 2-4 of the package docstring)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

from .._cloud import CameraModel, inv_T, motion
from ._registration import (
    _check,
    _Frame,
    _icp,
    _icp_levels,
    _make_frame,
    _normal_spread,
    _overlap,
    _reg,
    _relocalize,
    _rgbd_step,
)
from .local_map import _LocalMap
from .params import FrameStatus, OdometryParams

_NAN44 = np.full((4, 4), np.nan)

#: An odometry edge of the pose graph: (keyframe, frame, T_keyframe_frame, information).
OdometryEdge = tuple[int, int, npt.NDArray[np.float64], npt.NDArray[np.float64]]


@dataclass
class _Tracking:
    """The state of tracking a sequence, one :meth:`add` per input frame.

    Poses are ``T_world_camera``; the world frame is the camera of the first tracked frame.
    """

    camera: CameraModel
    cfg: OdometryParams
    poses: list[npt.NDArray[np.float64]] = field(default_factory=list)
    status: list[FrameStatus] = field(default_factory=list)
    warnings: list[str] = field(default_factory=list)
    frames: dict[int, _Frame] = field(default_factory=dict)  # keyframes only
    kf_ids: list[int] = field(default_factory=list)
    kf_pose: dict[int, npt.NDArray[np.float64]] = field(default_factory=dict)  # T_world_kf
    #: frame -> (its keyframe, T_kf_frame): how the frame follows its keyframe's optimised pose
    rel_to_kf: dict[int, tuple[int, npt.NDArray[np.float64]]] = field(default_factory=dict)
    odo_edges: list[OdometryEdge] = field(default_factory=list)
    last_pose: npt.NDArray[np.float64] | None = None  # T_world of the last tracked frame
    prev: _Frame | None = None  # the last tracked frame
    velocity: npt.NDArray[np.float64] = field(default_factory=lambda: np.eye(4))
    """The last frame-to-frame motion, in the previous camera's frame."""
    local_map: _LocalMap | None = None

    def _track_model(self, fr: _Frame) -> tuple[npt.NDArray[np.float64], float, float] | None:
        """Frame-to-model step: ICP of the frame against the local map (the last
        ``local_map_keyframes`` keyframes and the last frame, fused) from the last pose. When
        that fails the test or its fitness is below ``fallback_fitness``, ICP also starts from
        the constant-velocity prediction and from a global registration (FPFH + RANSAC) against
        the last frame, and the fittest start that passes the test wins (a wrong minimum that
        just passes the test is what breaks tracking at 3 Hz). ``(T_world_frame, fitness,
        rmse)``, or None when no start passes."""
        cfg, last_pose, prev = self.cfg, self.last_pose, self.prev
        assert last_pose is not None and prev is not None
        if self.local_map is None:
            self.local_map = _LocalMap(cfg)
        recent = self.kf_ids[-cfg.local_map_keyframes :]
        members = [(self.frames[k], self.kf_pose[k]) for k in recent]
        if prev.index not in self.frames:
            members.append((prev, last_pose))
        self.local_map.update(members)
        levels = self.local_map.levels

        def attempt(init: npt.NDArray[np.float64]):
            T, fit, rmse = _icp_levels(fr.levels, levels, init, cfg)
            return None if _check(fit, rmse, inv_T(last_pose) @ T, cfg) else (T, fit, rmse)

        best = attempt(last_pose)
        if best is not None and best[1] >= cfg.fallback_fitness:
            return best
        starts = []
        if not np.allclose(self.velocity, np.eye(4)):
            starts.append(lambda: last_pose @ self.velocity)
        if cfg.relocalize:
            starts.append(lambda: last_pose @ _relocalize(fr, prev, cfg)[0])
        for start in starts:
            got = attempt(start())
            if got is not None and (best is None or got[1] > best[1]):
                best = got
            if best is not None and best[1] >= cfg.fallback_fitness:
                break
        return best

    def _skip(self, i: int, fitness: float, rmse: float, reason: str, warning: str) -> None:
        self.status.append(FrameStatus(i, False, False, -1, fitness, rmse, "skipped", reason))
        self.poses.append(_NAN44)
        self.warnings.append(warning)
        self.velocity = np.eye(4)

    def add(
        self,
        i: int,
        depth: npt.NDArray[np.float32],
        color: npt.NDArray[np.uint8] | None,
        name: str,
        min_valid: float,
    ) -> None:
        """Track frame ``i`` (depth in metres, checked), or skip it with a warning naming
        ``name``; a frame with fewer than ``min_valid`` valid pixels is skipped."""
        cfg, camera = self.cfg, self.camera
        n_valid = int(np.count_nonzero(depth > 0))
        if n_valid < min_valid:
            reason = f"only {n_valid} valid depth pixels (< {cfg.min_valid_fraction:.0%})"
            self._skip(i, np.nan, np.nan, reason, f"{name}: skipped: {reason}")
            return
        fr = _make_frame(i, depth, camera, cfg, color)
        if not self.kf_ids:  # first tracked frame: the world origin
            self.frames[i] = fr
            self.kf_ids.append(i)
            self.kf_pose[i] = np.eye(4)
            self.rel_to_kf[i] = (i, np.eye(4))
            self.last_pose = np.eye(4)
            self.prev = fr
            self.poses.append(np.eye(4))
            self.status.append(FrameStatus(i, True, True, -1, np.nan, np.nan, "first"))
            return
        kf = self.kf_ids[-1]
        kfr = self.frames[kf]
        last_pose, prev, kf_pose = self.last_pose, self.prev, self.kf_pose
        assert last_pose is not None and prev is not None
        T_kf = None
        fit_kf = 0.0
        # 0. frame-to-model: against the last keyframes fused
        if cfg.method == "icp" and cfg.local_map_keyframes > 0:
            got = self._track_model(fr)
            if got is not None:
                pose, fit, rmse = got
                how, reference = "model", kf
                T_kf = inv_T(kf_pose[kf]) @ pose
                fit_kf = _overlap(kfr, fr, T_kf, camera, cfg.overlap_tol_m)
        # 1. against the keyframe, from the last pose, when it overlaps well (least drift)
        if T_kf is None and kf != prev.index and cfg.method == "icp":
            T_r, fit_r, rmse_r = _icp(fr, kfr, inv_T(kf_pose[kf]) @ last_pose, cfg)
            step = inv_T(last_pose) @ kf_pose[kf] @ T_r
            if fit_r >= cfg.keyframe_min_fitness and not _check(fit_r, rmse_r, step, cfg):
                T_kf, fit, rmse, how, reference = T_r, fit_r, rmse_r, "icp", kf
                pose = kf_pose[kf] @ T_kf
                fit_kf = fit
        # 2. otherwise frame-to-frame against the last tracked frame
        if T_kf is None:
            init = self.velocity if cfg.constant_velocity else np.eye(4)  # T_prev_frame guess
            if cfg.method == "rgbd":
                T, fit, rmse = _rgbd_step(fr, prev, init, camera, cfg)
                how = "rgbd"
            else:
                T, fit, rmse = _icp(fr, prev, init, cfg)
                how = "icp"
            reason = _check(fit, rmse, T, cfg)
            if reason and cfg.constant_velocity and not np.allclose(init, np.eye(4)):
                T2, fit2, rmse2 = _icp(fr, prev, np.eye(4), cfg)  # the motion model misled ICP
                if not _check(fit2, rmse2, T2, cfg):
                    T, fit, rmse, reason = T2, fit2, rmse2, ""
            if reason and cfg.relocalize:
                T2, fit2, rmse2 = _relocalize(fr, prev, cfg)
                if not _check(fit2, rmse2, T2, cfg):
                    T, fit, rmse, reason, how = T2, fit2, rmse2, "", "relocalized"
            if reason:
                warning = f"{name}: skipped, cannot be tracked against frame {prev.index}: {reason}"
                self._skip(i, fit, rmse, reason, warning)
                return
            pose = last_pose @ T
            reference = prev.index
            T_kf = inv_T(kf_pose[kf]) @ pose
            fit_kf = fit if reference == kf else 0.0  # tracked past the keyframe: new keyframe
        # the frame that constrains this one (for the edge information if it is a keyframe)
        ref_frame, T_ref = (kfr, T_kf) if reference == kf else (prev, inv_T(last_pose) @ pose)
        self.velocity = inv_T(last_pose) @ pose
        self.last_pose = pose
        self.prev = fr
        t_kf, r_kf = motion(T_kf)
        is_kf = (
            t_kf > cfg.keyframe_translation_m
            or r_kf > cfg.keyframe_rotation_deg
            or fit_kf < cfg.keyframe_min_fitness
        )
        if is_kf:
            info = _reg.get_information_matrix_from_point_clouds(
                fr.fine, ref_frame.fine, cfg.fine_distance_m, T_ref
            )
            self.odo_edges.append((kf, i, T_kf, np.asarray(info).copy()))
            self.frames[i] = fr
            self.kf_ids.append(i)
            kf_pose[i] = pose
            self.rel_to_kf[i] = (i, np.eye(4))
        else:
            self.rel_to_kf[i] = (kf, T_kf)
        self.poses.append(pose)
        self.status.append(FrameStatus(i, True, is_kf, reference, fit, rmse, how))
        spread = _normal_spread(fr.fine)
        if spread < cfg.min_normal_spread:  # tracked, but depth cannot pin it down
            self.warnings.append(
                f"{name}: pose ill-constrained: the depth shows too few surface orientations "
                f"(normal spread {spread:.3f} < {cfg.min_normal_spread}); it may slide along "
                "a plane"
            )
