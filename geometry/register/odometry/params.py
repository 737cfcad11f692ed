"""Tuning (:class:`OdometryParams`) and results of :func:`rgbd_odometry`."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt


@dataclass(frozen=True, slots=True)
class OdometryParams:
    """Tuning of :func:`rgbd_odometry` (metres, degrees); defaults fit Kinect-class 640x480 depth.

    Attributes
    ----------
    method : {"icp", "rgbd"}
        Frame-to-frame step: point-to-plane ICP (default, several times faster here) or open3d's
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
        ICP correspondence distances of the coarsest and finest levels (levels between them in
        geometric steps).
    icp_iterations, icp_relative_change : int, float
        ICP stopping criteria per level.
    icp_levels : int
        Levels of the coarse-to-fine pyramid, voxel ``voxel_m * 2**k`` (3: 3, 6 and 12 cm).
    icp_kernel, icp_kernel_scale : {"tukey", "huber", "none"}, float
        Robust loss of point-to-plane ICP (open3d ``TukeyLoss`` / ``HuberLoss``), its width a
        multiple of each level's correspondence distance; "none" is plain least squares.
    local_map_keyframes : int
        Frame-to-model tracking: each frame is registered to the last this many keyframes (and
        the last frame) fused in the world frame; 0 registers to the keyframe or previous frame
        only (before issue 14).
    fallback_fitness : float
        Frame-to-model fitness below which the constant-velocity start and a global
        registration start are also tried, the fittest winning.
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
    min_normal_spread : float
        A tracked frame whose normals' second moment has a smaller least eigenvalue (about 0 for
        one bare plane, 0.11-0.29 on the kitchen) gets a warning: its pose may slide along the
        plane. Poses are not changed.
    constant_velocity : bool
        Frame-to-frame step: start ICP from the last motion instead of from no motion (worse at
        3 Hz, measured). Frame-to-model tracking tries that start anyway when the first fails.
    seed : int
        Seed of the relocalisation RANSAC.
    """

    method: str = "icp"  # "icp" (point-to-plane, default) or "rgbd" (open3d hybrid odometry)
    stride: int = 2  # back-project every stride-th pixel row/column
    voxel_m: float = 0.03
    max_points: int = 20_000  # per frame after the voxel filter (uniform thinning beyond)
    depth_min_m: float = 0.3
    depth_max_m: float = 4.0
    coarse_distance_m: float = 0.25  # ICP correspondence distance, coarsest level
    fine_distance_m: float = 0.05  # ICP correspondence distance, fine level
    icp_iterations: int = 30
    icp_levels: int = 3  # pyramid levels, voxel_m * 2**k
    icp_kernel: str = "tukey"  # robust loss of point-to-plane ICP: "none", "tukey", "huber"
    icp_kernel_scale: float = 1.0  # kernel width / the level's correspondence distance
    local_map_keyframes: int = 8  # frame-to-model: track against the last N keyframes fused
    fallback_fitness: float = 0.75  # below this, frame-to-model also tries other starts
    min_normal_spread: float = 0.02  # warn when a tracked frame is this close to one plane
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
        if self.icp_kernel not in ("none", "tukey", "huber"):
            raise ValueError(
                f"icp_kernel: expected 'none', 'tukey' or 'huber', got {self.icp_kernel!r}"
            )
        if self.icp_levels < 1:
            raise ValueError(f"icp_levels must be >= 1, got {self.icp_levels}")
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
        Index of the keyframe it was registered to (for ``"model"``: the newest keyframe of the
        local map; -1 for the first tracked frame or a skip).
    fitness : float
        ICP inlier fraction at ``fine_distance_m`` (against the local map for ``"model"``; NaN
        for the first frame).
    rmse_m : float
        ICP inlier RMSE, metres.
    method : str
        ``"first"``, ``"model"`` (frame-to-model), ``"icp"`` (to the keyframe or previous
        frame), ``"rgbd"``, ``"relocalized"`` or ``"skipped"``.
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
