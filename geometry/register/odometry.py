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

Measured on the 7-Scenes kitchen, 30 consecutive 640x480 frames (``bench/register.py``, CPU time
on a loaded 2-core machine): this ICP path ~20 frames per CPU-second, ATE 3.2 mm; open3d's
``compute_rgbd_odometry`` (hybrid Jacobian) ~2.6 frames per CPU-second, ATE 2.1 mm after the pose
graph (6.6 mm before). Both are far inside the 5 cm target, so ICP is the default and
``method="rgbd"`` selects open3d's odometry for the frame-to-frame step (failure test, keyframes
and pose graph unchanged). 7-Scenes colour is not pixel-registered to depth; the hybrid term gets
a constant intensity (depth term only) unless ``colors`` are given.

Poses are camera-to-world ``T_world_camera``; the world frame is the camera frame of the first
tracked frame.
"""

from __future__ import annotations

import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt
import open3d as o3d

from ._cloud import (
    CameraModel,
    RegisterInputError,
    check_depth,
    depth_points,
    inv_T,
    motion,
    to_o3d,
)

__all__ = [
    "FrameStatus",
    "LoopClosure",
    "OdometryConfig",
    "OdometryResult",
    "rgbd_odometry",
]

_reg = o3d.pipelines.registration


@dataclass(frozen=True, slots=True)
class OdometryConfig:
    """Tuning of :func:`rgbd_odometry` (metres, degrees); defaults fit Kinect-class 640x480 depth.

    Attributes
    ----------
    method : {"icp", "rgbd"}
        Frame-to-frame step: point-to-plane ICP (default, ~7x faster here) or open3d's
        ``compute_rgbd_odometry`` with the hybrid Jacobian (fails at 3 Hz: 46 cm ATE on the
        every-10th kitchen frames).
    stride : int
        Back-project every ``stride``-th pixel row and column.
    voxel_m, max_points : float, int
        Voxel size of the tracking clouds (the coarse level uses twice it) and the most points
        kept per frame (uniform thinning beyond; bounds the cost of a noise frame).
    depth_min_m, depth_max_m : float
        Depth range used for tracking.
    coarse_distance_m, fine_distance_m : float
        ICP correspondence distances of the coarse and fine levels.
    icp_iterations, icp_relative_change : int, float
        ICP stopping criteria per level.
    min_valid_fraction : float
        A frame with fewer valid depth pixels (share of all pixels) is skipped.
    min_fitness, max_rmse_m : float
        Failure test: ICP inlier share at ``fine_distance_m`` and inlier RMS distance.
    max_step_translation_m, max_step_rotation_deg : float
        Failure test: largest motion from the last tracked frame (per input step).
    relocalize, relocalize_iterations : bool, int
        Retry a failed frame by FPFH + RANSAC global registration (that many trials).
    keyframe_translation_m, keyframe_rotation_deg, keyframe_min_fitness : float
        New keyframe after this much motion from the keyframe, or when the frame overlaps it less.
    loop_closure, loop_min_overlap, loop_max_candidates, loop_min_fitness : bool, float, int, float
        Loop candidates: keyframe pairs with at least this projective overlap; per keyframe the
        oldest ``loop_max_candidates`` are verified by ICP with at least ``loop_min_fitness``.
    overlap_tol_m : float
        Depth agreement for the overlap test.
    constant_velocity : bool
        Start ICP from the last motion instead of from no motion (worse at 3 Hz, measured).
    seed : int
        Seed of the relocalisation RANSAC.
    """

    method: str = "icp"  # "icp" (point-to-plane, default) or "rgbd" (open3d hybrid odometry)
    stride: int = 2  # back-project every stride-th pixel row/column
    voxel_m: float = 0.03
    max_points: int = 20_000  # per frame after the voxel filter (uniform thinning beyond)
    depth_min_m: float = 0.3
    depth_max_m: float = 4.0
    coarse_distance_m: float = 0.15  # ICP correspondence distance, coarse level (2 voxel_m)
    fine_distance_m: float = 0.05  # ICP correspondence distance, fine level
    icp_iterations: int = 30
    icp_relative_change: float = 1e-6  # ICP stops when fitness and RMSE change less than this
    min_valid_fraction: float = 0.05  # of the pixels
    min_fitness: float = 0.5  # at fine_distance_m
    max_rmse_m: float = 0.03
    max_step_translation_m: float = 0.5
    max_step_rotation_deg: float = 45.0
    relocalize: bool = True  # retry a failed frame with global registration
    relocalize_iterations: int = 20_000  # RANSAC trials of that retry
    keyframe_translation_m: float = 0.10
    keyframe_rotation_deg: float = 10.0
    keyframe_min_fitness: float = 0.8
    loop_closure: bool = True
    loop_min_overlap: float = 0.3
    loop_max_candidates: int = 2  # per keyframe, oldest overlapping keyframes first
    loop_min_fitness: float = 0.6
    overlap_tol_m: float = 0.05
    constant_velocity: bool = False  # initial guess: last motion repeated (else no motion)
    seed: int = 0

    def __post_init__(self) -> None:
        if self.method not in ("icp", "rgbd"):
            raise ValueError(f"method: expected 'icp' or 'rgbd', got {self.method!r}")
        for name in ("voxel_m", "coarse_distance_m", "fine_distance_m", "max_rmse_m"):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if self.stride < 1:
            raise ValueError(f"stride must be >= 1, got {self.stride}")


@dataclass(frozen=True, slots=True)
class FrameStatus:
    """What happened to one input frame.

    Attributes
    ----------
    index : int
        Position in the input sequence.
    tracked : bool
        False when the frame was skipped (its pose is NaN).
    keyframe : bool
    reference : int
        Index of the keyframe it was registered to (-1 for the first tracked frame or a skip).
    fitness : float
        ICP inlier fraction at ``fine_distance_m`` (NaN for the first frame).
    rmse_m : float
        ICP inlier RMSE, metres.
    method : str
        ``"first"``, ``"icp"``, ``"rgbd"``, ``"relocalized"`` or ``"skipped"``.
    reason : str
        Why the frame was skipped, or empty.
    """

    index: int
    tracked: bool
    keyframe: bool
    reference: int
    fitness: float
    rmse_m: float
    method: str
    reason: str = ""


@dataclass(frozen=True, slots=True)
class LoopClosure:
    """An accepted loop edge between two keyframes (frame indices), ``p_a = T_a_b @ p_b``."""

    a: int
    b: int
    overlap: float
    fitness: float
    rmse_m: float
    T_a_b: npt.NDArray[np.float64] = field(repr=False)


@dataclass(frozen=True)
class OdometryResult:
    """Output of :func:`rgbd_odometry`.

    Attributes
    ----------
    poses : (N, 4, 4) float64
        Camera-to-world per input frame, world = first tracked camera; all-NaN for skipped frames.
    status : tuple of FrameStatus, length N
    keyframes : tuple of int
        Frame indices of the keyframes (pose-graph nodes), in order.
    loop_closures : tuple of LoopClosure
    warnings : tuple of str
        One line per skipped frame (and other anomalies).
    poses_odometry : (N, 4, 4) float64
        The poses before pose-graph optimisation.
    wall_s : dict of str to float
        Wall time of ``tracking``, ``loops``, ``optimisation`` and ``total``.
    """

    poses: npt.NDArray[np.float64]
    status: tuple[FrameStatus, ...]
    keyframes: tuple[int, ...]
    loop_closures: tuple[LoopClosure, ...]
    warnings: tuple[str, ...]
    poses_odometry: npt.NDArray[np.float64]
    wall_s: dict[str, float]

    @property
    def tracked(self) -> npt.NDArray[np.bool_]:
        """(N,) True where the frame has a pose."""
        return np.array([s.tracked for s in self.status], dtype=bool)

    @property
    def n_skipped(self) -> int:
        """Number of frames without a pose."""
        return int((~self.tracked).sum())


@dataclass
class _Frame:
    index: int
    fine: o3d.geometry.PointCloud
    coarse: o3d.geometry.PointCloud
    depth_small: npt.NDArray[np.float32]  # every 4th pixel, for overlap tests
    rgbd: o3d.geometry.RGBDImage | None = None


_OVERLAP_STEP = 4


def _make_frame(
    index: int,
    depth: npt.NDArray[np.float32],
    camera: CameraModel,
    cfg: OdometryConfig,
    color: npt.NDArray[np.uint8] | None,
) -> _Frame:
    pts = depth_points(
        depth, camera, stride=cfg.stride, depth_min_m=cfg.depth_min_m, depth_max_m=cfg.depth_max_m
    )
    fine = to_o3d(pts).voxel_down_sample(cfg.voxel_m)
    if len(fine.points) > cfg.max_points:  # bounded cost whatever the frame (noise fills volume)
        fine = fine.uniform_down_sample(int(np.ceil(len(fine.points) / cfg.max_points)))
    coarse = fine.voxel_down_sample(2.0 * cfg.voxel_m)
    if len(coarse.points) > cfg.max_points // 4:
        coarse = coarse.uniform_down_sample(int(np.ceil(4 * len(coarse.points) / cfg.max_points)))
    for c, v in ((fine, cfg.voxel_m), (coarse, 2.0 * cfg.voxel_m)):
        c.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.5 * v, max_nn=20))
        c.orient_normals_towards_camera_location(np.zeros(3))
    small = np.ascontiguousarray(depth[::_OVERLAP_STEP, ::_OVERLAP_STEP])
    rgbd = None
    if cfg.method == "rgbd":
        d0 = np.nan_to_num(depth, nan=0.0).astype(np.float32)
        if color is None:
            col = np.full((*depth.shape, 3), 128, np.uint8)
        else:
            col = np.ascontiguousarray(color[..., :3], dtype=np.uint8)
        rgbd = o3d.geometry.RGBDImage.create_from_color_and_depth(
            o3d.geometry.Image(col),
            o3d.geometry.Image(d0),
            depth_scale=1.0,
            depth_trunc=cfg.depth_max_m,
            convert_rgb_to_intensity=True,
        )
    return _Frame(index, fine, coarse, small, rgbd)


def _icp(
    src: _Frame,
    tgt: _Frame,
    init: npt.NDArray[np.float64],
    cfg: OdometryConfig,
    *,
    coarse: bool = True,
) -> tuple[npt.NDArray[np.float64], float, float]:
    """Coarse-to-fine point-to-plane ICP; returns (T_tgt_src, fitness, rmse) at the fine level."""
    est = _reg.TransformationEstimationPointToPlane()
    crit = _reg.ICPConvergenceCriteria(
        relative_fitness=cfg.icp_relative_change,
        relative_rmse=cfg.icp_relative_change,
        max_iteration=cfg.icp_iterations,
    )
    T = init
    if coarse:
        r = _reg.registration_icp(src.coarse, tgt.coarse, cfg.coarse_distance_m, init, est, crit)
        T = r.transformation
        if r.fitness < 0.5 * cfg.min_fitness:  # hopeless even at the coarse distance: stop here
            return np.asarray(T).copy(), float(r.fitness), float(r.inlier_rmse)
    r = _reg.registration_icp(src.fine, tgt.fine, cfg.fine_distance_m, T, est, crit)
    return np.asarray(r.transformation).copy(), float(r.fitness), float(r.inlier_rmse)


def _relocalize(
    src: _Frame, tgt: _Frame, cfg: OdometryConfig
) -> tuple[npt.NDArray[np.float64], float, float]:
    """Global registration (FPFH + RANSAC) then ICP; fitness 0 when it cannot run."""
    from .global_ import global_register

    try:
        g = global_register(
            src.fine, tgt.fine, voxel_m=2.0 * cfg.voxel_m, seed=cfg.seed,
            icp_distance_m=cfg.fine_distance_m, max_iterations=cfg.relocalize_iterations,
        )  # fmt: skip
    except RegisterInputError:
        return np.eye(4), 0.0, np.inf
    return _icp(src, tgt, g.T, cfg)


def _rgbd_step(
    src: _Frame,
    tgt: _Frame,
    init: npt.NDArray[np.float64],
    camera: CameraModel,
    cfg: OdometryConfig,
) -> tuple[npt.NDArray[np.float64], float, float]:
    intr = o3d.camera.PinholeCameraIntrinsic(
        int(camera.width), int(camera.height), camera.fx, camera.fy, camera.cx, camera.cy
    )
    opt = o3d.pipelines.odometry.OdometryOption(
        depth_diff_max=0.07, depth_min=cfg.depth_min_m, depth_max=cfg.depth_max_m
    )
    ok, T, _ = o3d.pipelines.odometry.compute_rgbd_odometry(
        src.rgbd,
        tgt.rgbd,
        intr,
        init,
        o3d.pipelines.odometry.RGBDOdometryJacobianFromHybridTerm(),
        opt,
    )
    T = np.asarray(T).copy() if ok else init
    e = _reg.evaluate_registration(src.fine, tgt.fine, cfg.fine_distance_m, T)
    return T, float(e.fitness) if ok else 0.0, float(e.inlier_rmse)


def _check(fitness: float, rmse: float, step: npt.NDArray[np.float64], cfg: OdometryConfig) -> str:
    """Empty string when the registration passes the failure test, else the reason."""
    if not fitness >= cfg.min_fitness:
        return f"ICP fitness {fitness:.2f} < {cfg.min_fitness}"
    if not rmse <= cfg.max_rmse_m:
        return f"ICP inlier RMSE {rmse * 1000:.1f} mm > {cfg.max_rmse_m * 1000:.1f} mm"
    t, r = motion(step)
    if t > cfg.max_step_translation_m or r > cfg.max_step_rotation_deg:
        return (
            f"step {t:.2f} m / {r:.1f} deg from the last tracked frame exceeds "
            f"{cfg.max_step_translation_m} m / {cfg.max_step_rotation_deg} deg"
        )
    return ""


def _overlap(
    a: _Frame, b: _Frame, T_a_b: npt.NDArray[np.float64], camera: CameraModel, tol: float
) -> float:
    """Share of b's fine points that land on a's depth image within ``tol`` of its depth."""
    pb = np.asarray(b.fine.points)
    if pb.shape[0] == 0:
        return 0.0
    pa = pb @ T_a_b[:3, :3].T + T_a_b[:3, 3]
    z = pa[:, 2]
    with np.errstate(divide="ignore", invalid="ignore"):
        u = np.rint((camera.fx * pa[:, 0] / z + camera.cx) / _OVERLAP_STEP).astype(
            np.int64, copy=False
        )
        v = np.rint((camera.fy * pa[:, 1] / z + camera.cy) / _OVERLAP_STEP).astype(
            np.int64, copy=False
        )
    h, w = a.depth_small.shape
    ok = (z > 0) & (u >= 0) & (u < w) & (v >= 0) & (v < h)
    if not ok.any():
        return 0.0
    d = a.depth_small[v[ok], u[ok]]
    hit = np.abs(d - z[ok]) < tol  # NaN depth compares False
    return float(hit.sum()) / float(pb.shape[0])


def rgbd_odometry(
    depths: Iterable[npt.ArrayLike],
    camera: CameraModel,
    *,
    config: OdometryConfig | None = None,
    colors: Sequence[npt.ArrayLike | None] | None = None,
    n_frames: int | None = None,
    names: Sequence[str] | None = None,
    progress: Callable[[int, int | None], None] | None = None,
) -> OdometryResult:
    """Estimate camera-to-world poses of an RGB-D sequence (see the module docstring).

    Parameters
    ----------
    depths : iterable of (H, W) float arrays
        Depth in metres, NaN (or <= 0) where invalid, in sequence order; consumed once, so a
        generator that reads files lazily keeps memory flat.
    camera : Intrinsics-like
        ``fx, fy, cx, cy, width, height`` of the depth camera (pixels); every frame must be
        ``height x width``.
    config : OdometryConfig, optional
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
    cfg = config or OdometryConfig()
    t0 = time.perf_counter()
    min_valid = cfg.min_valid_fraction * camera.width * camera.height

    poses: list[npt.NDArray[np.float64]] = []
    status: list[FrameStatus] = []
    warnings: list[str] = []
    frames: dict[int, _Frame] = {}  # keyframes only
    kf_ids: list[int] = []
    kf_pose: dict[int, npt.NDArray[np.float64]] = {}  # T_world_kf
    rel_to_kf: dict[int, tuple[int, npt.NDArray[np.float64]]] = {}  # frame -> (kf, T_kf_frame)
    odo_edges: list[tuple[int, int, npt.NDArray[np.float64], npt.NDArray[np.float64]]] = []
    last_pose: npt.NDArray[np.float64] | None = None  # T_world of the last tracked frame
    prev: _Frame | None = None  # the last tracked frame
    velocity = np.eye(4)  # last frame-to-frame motion, in the previous camera's frame
    nan44 = np.full((4, 4), np.nan)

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
            n_valid = int(np.count_nonzero(depth > 0))
            if n_valid < min_valid:
                reason = f"only {n_valid} valid depth pixels (< {cfg.min_valid_fraction:.0%})"
                status.append(FrameStatus(i, False, False, -1, np.nan, np.nan, "skipped", reason))
                poses.append(nan44)
                warnings.append(f"{name(i)}: skipped: {reason}")
                velocity = np.eye(4)
                if progress:
                    progress(i + 1, n_frames)
                continue
            fr = _make_frame(i, depth, camera, cfg, color)
            if not kf_ids:  # first tracked frame: the world origin
                frames[i] = fr
                kf_ids.append(i)
                kf_pose[i] = np.eye(4)
                rel_to_kf[i] = (i, np.eye(4))
                last_pose = np.eye(4)
                prev = fr
                poses.append(np.eye(4))
                status.append(FrameStatus(i, True, True, -1, np.nan, np.nan, "first"))
                if progress:
                    progress(i + 1, n_frames)
                continue
            kf = kf_ids[-1]
            kfr = frames[kf]
            assert last_pose is not None and prev is not None
            T_kf = None
            # 1. against the keyframe, from the last pose, when it overlaps well (least drift)
            if kf != prev.index and cfg.method == "icp":
                T_r, fit_r, rmse_r = _icp(fr, kfr, inv_T(kf_pose[kf]) @ last_pose, cfg)
                step = inv_T(last_pose) @ kf_pose[kf] @ T_r
                if fit_r >= cfg.keyframe_min_fitness and not _check(fit_r, rmse_r, step, cfg):
                    T_kf, fit, rmse, how, reference = T_r, fit_r, rmse_r, "icp", kf
                    pose = kf_pose[kf] @ T_kf
            # 2. otherwise frame-to-frame against the last tracked frame
            if T_kf is None:
                init = velocity if cfg.constant_velocity else np.eye(4)  # T_prev_frame guess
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
                    status.append(FrameStatus(i, False, False, -1, fit, rmse, "skipped", reason))
                    poses.append(nan44)
                    warnings.append(
                        f"{name(i)}: skipped, cannot be tracked against frame {prev.index}: "
                        f"{reason}"
                    )
                    velocity = np.eye(4)
                    if progress:
                        progress(i + 1, n_frames)
                    continue
                pose = last_pose @ T
                reference = prev.index
                T_kf = inv_T(kf_pose[kf]) @ pose
            fit_kf = fit if reference == kf else 0.0  # tracked past the keyframe: new keyframe
            # the frame that constrains this one (for the edge information if it is a keyframe)
            ref_frame, T_ref = (kfr, T_kf) if reference == kf else (prev, inv_T(last_pose) @ pose)
            velocity = inv_T(last_pose) @ pose
            last_pose = pose
            prev = fr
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
                odo_edges.append((kf, i, T_kf, np.asarray(info).copy()))
                frames[i] = fr
                kf_ids.append(i)
                kf_pose[i] = pose
                rel_to_kf[i] = (i, np.eye(4))
            else:
                rel_to_kf[i] = (kf, T_kf)
            poses.append(pose)
            status.append(FrameStatus(i, True, is_kf, reference, fit, rmse, how))
            if progress:
                progress(i + 1, n_frames)
        t_track = time.perf_counter()

        if not status:
            raise RegisterInputError("no depth frames given")
        poses_odo = np.array(poses, dtype=np.float64)

        loops: list[LoopClosure] = []
        if cfg.loop_closure and len(kf_ids) > 2:
            loops = _loop_closures(kf_ids, frames, kf_pose, camera, cfg)
        t_loops = time.perf_counter()

        if loops:
            kf_opt = _optimise(kf_ids, kf_pose, odo_edges, loops, frames, cfg)
            out = poses_odo.copy()
            for i, (kf, T_kf_f) in rel_to_kf.items():
                out[i] = kf_opt[kf] @ T_kf_f
        else:
            out = poses_odo.copy()
        t_opt = time.perf_counter()

    return OdometryResult(
        poses=out,
        status=tuple(status),
        keyframes=tuple(kf_ids),
        loop_closures=tuple(loops),
        warnings=tuple(warnings),
        poses_odometry=poses_odo,
        wall_s={
            "tracking": t_track - t0,
            "loops": t_loops - t_track,
            "optimisation": t_opt - t_loops,
            "total": t_opt - t0,
        },
    )


def _loop_closures(
    kf_ids: list[int],
    frames: dict[int, _Frame],
    kf_pose: dict[int, npt.NDArray[np.float64]],
    camera: CameraModel,
    cfg: OdometryConfig,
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


def _optimise(
    kf_ids: list[int],
    kf_pose: dict[int, npt.NDArray[np.float64]],
    odo_edges: list[tuple[int, int, npt.NDArray[np.float64], npt.NDArray[np.float64]]],
    loops: list[LoopClosure],
    frames: dict[int, _Frame],
    cfg: OdometryConfig,
) -> dict[int, npt.NDArray[np.float64]]:
    """Pose graph over keyframes; open3d edges map source-node points into the target node."""
    node = {f: k for k, f in enumerate(kf_ids)}
    graph = _reg.PoseGraph()
    for f in kf_ids:
        graph.nodes.append(_reg.PoseGraphNode(kf_pose[f]))
    for kf, f, T_kf_f, info in odo_edges:  # source f, target kf
        graph.edges.append(_reg.PoseGraphEdge(node[f], node[kf], T_kf_f, info, uncertain=False))
    for lc in loops:
        info = _reg.get_information_matrix_from_point_clouds(
            frames[lc.b].fine, frames[lc.a].fine, cfg.fine_distance_m, lc.T_a_b
        )
        graph.edges.append(
            _reg.PoseGraphEdge(node[lc.b], node[lc.a], lc.T_a_b, info, uncertain=True)
        )
    option = _reg.GlobalOptimizationOption(
        max_correspondence_distance=cfg.fine_distance_m,
        edge_prune_threshold=0.25,
        preference_loop_closure=1.0,
        reference_node=0,
    )
    _reg.global_optimization(
        graph,
        _reg.GlobalOptimizationLevenbergMarquardt(),
        _reg.GlobalOptimizationConvergenceCriteria(),
        option,
    )
    return {f: np.asarray(graph.nodes[node[f]].pose).copy() for f in kf_ids}
