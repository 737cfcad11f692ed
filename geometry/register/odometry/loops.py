"""Loop closure (step 5): keyframe pairs that overlap under the current poses, verified by ICP."""

from __future__ import annotations

import numpy as np
import numpy.typing as npt

from .._cloud import CameraModel, inv_T, motion
from ._registration import _Frame, _icp, _overlap
from .params import LoopClosure, OdometryParams


def _loop_closures(
    kf_ids: list[int],
    frames: dict[int, _Frame],
    kf_pose: dict[int, npt.NDArray[np.float64]],
    camera: CameraModel,
    cfg: OdometryParams,
) -> list[LoopClosure]:
    loops: list[LoopClosure] = []
    for jb in range(2, len(kf_ids)):
        b = kf_ids[jb]
        cands = []
        for ja in range(jb - 1):
            a = kf_ids[ja]
            T_a_b = inv_T(kf_pose[a]) @ kf_pose[b]
            ov = min(
                _overlap(frames[a], frames[b], T_a_b, camera, cfg.overlap_tol_m),
                _overlap(frames[b], frames[a], inv_T(T_a_b), camera, cfg.overlap_tol_m),
            )
            if ov >= cfg.loop_min_overlap:
                cands.append((ov, a, T_a_b))
        cands.sort(key=lambda c: c[1])  # oldest first: long loops correct the most drift
        for ov, a, T_a_b in cands[: cfg.loop_max_candidates]:
            T, fit, rmse = _icp(frames[b], frames[a], T_a_b, cfg)
            corr_t, corr_r = motion(inv_T(T_a_b) @ T)
            if (
                fit >= cfg.loop_min_fitness
                and rmse <= cfg.max_rmse_m
                and corr_t <= cfg.max_step_translation_m
                and corr_r <= cfg.max_step_rotation_deg
            ):
                loops.append(LoopClosure(a, b, ov, fit, rmse, T))
    return loops
