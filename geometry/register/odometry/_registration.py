"""What tracking and loop closure register with: frames, coarse-to-fine ICP, relocalisation by
global registration, open3d's RGB-D odometry step, the failure test, projective overlap."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import open3d as o3d

from .._cloud import CameraModel, RegisterInputError, depth_points, motion, to_o3d
from .params import OdometryParams

_reg = o3d.pipelines.registration


@dataclass
class _Frame:
    index: int
    levels: tuple[o3d.geometry.PointCloud, ...]  # coarsest first; the finest is at voxel_m
    depth_small: npt.NDArray[np.float32]  # every 4th pixel, for overlap tests
    rgbd: o3d.geometry.RGBDImage | None = None

    @property
    def fine(self) -> o3d.geometry.PointCloud:
        return self.levels[-1]


_OVERLAP_STEP = 4


def _pyramid(
    fine: o3d.geometry.PointCloud, cfg: OdometryParams
) -> tuple[o3d.geometry.PointCloud, ...]:
    """``icp_levels`` clouds at voxel ``voxel_m * 2**k`` (coarsest first), level k holding at
    most ``max_points / 4**k`` points (normals are estimated afterwards)."""
    levels = [fine]
    for k in range(1, cfg.icp_levels):
        c = levels[-1].voxel_down_sample((2.0**k) * cfg.voxel_m)
        cap = max(cfg.max_points // 4**k, 1)
        if len(c.points) > cap:
            c = c.uniform_down_sample(int(np.ceil(len(c.points) / cap)))
        levels.append(c)
    return tuple(reversed(levels))


def _make_frame(
    index: int,
    depth: npt.NDArray[np.float32],
    camera: CameraModel,
    cfg: OdometryParams,
    color: npt.NDArray[np.uint8] | None,
) -> _Frame:
    pts = depth_points(
        depth, camera, stride=cfg.stride, depth_min_m=cfg.depth_min_m, depth_max_m=cfg.depth_max_m
    )
    fine = to_o3d(pts).voxel_down_sample(cfg.voxel_m)
    if len(fine.points) > cfg.max_points:  # bounded cost whatever the frame (noise fills volume)
        fine = fine.uniform_down_sample(int(np.ceil(len(fine.points) / cfg.max_points)))
    levels = _pyramid(fine, cfg)
    for k, c in enumerate(reversed(levels)):
        v = (2.0**k) * cfg.voxel_m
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
    return _Frame(index, levels, small, rgbd)


def _level_distances(n: int, cfg: OdometryParams) -> npt.NDArray[np.float64]:
    """Correspondence distance per level, coarsest first: ``coarse_distance_m`` down to
    ``fine_distance_m`` in geometric steps."""
    if n == 1:
        return np.array([cfg.fine_distance_m])
    return np.geomspace(cfg.coarse_distance_m, cfg.fine_distance_m, n)


def _estimation(distance_m: float, cfg: OdometryParams):
    """Point-to-plane estimation, with the robust kernel of ``cfg`` scaled to the level."""
    if cfg.icp_kernel == "none":
        return _reg.TransformationEstimationPointToPlane()
    k = cfg.icp_kernel_scale * distance_m
    loss = _reg.TukeyLoss(k=k) if cfg.icp_kernel == "tukey" else _reg.HuberLoss(k=k)
    return _reg.TransformationEstimationPointToPlane(loss)


def _icp_levels(
    src: tuple[o3d.geometry.PointCloud, ...],
    tgt: tuple[o3d.geometry.PointCloud, ...],
    init: npt.NDArray[np.float64],
    cfg: OdometryParams,
) -> tuple[npt.NDArray[np.float64], float, float]:
    """Coarse-to-fine point-to-plane ICP over matching pyramids (coarsest first); returns
    (T_tgt_src, fitness, rmse) at the finest level."""
    crit = _reg.ICPConvergenceCriteria(
        relative_fitness=cfg.icp_relative_change,
        relative_rmse=cfg.icp_relative_change,
        max_iteration=cfg.icp_iterations,
    )
    n = min(len(src), len(tgt))
    src, tgt = src[len(src) - n :], tgt[len(tgt) - n :]
    T = init
    for k, d in enumerate(_level_distances(n, cfg)):
        r = _reg.registration_icp(src[k], tgt[k], d, T, _estimation(d, cfg), crit)
        T = r.transformation
        if k == 0 and n > 1 and r.fitness < 0.5 * cfg.min_fitness:
            return np.asarray(T).copy(), float(r.fitness), float(r.inlier_rmse)  # hopeless
    return np.asarray(T).copy(), float(r.fitness), float(r.inlier_rmse)


def _icp(
    src: _Frame,
    tgt: _Frame,
    init: npt.NDArray[np.float64],
    cfg: OdometryParams,
) -> tuple[npt.NDArray[np.float64], float, float]:
    """Coarse-to-fine point-to-plane ICP of two frames; (T_tgt_src, fitness, rmse)."""
    return _icp_levels(src.levels, tgt.levels, init, cfg)


def _relocalize(
    src: _Frame, tgt: _Frame, cfg: OdometryParams
) -> tuple[npt.NDArray[np.float64], float, float]:
    """Global registration (FPFH + RANSAC, single-threaded so that ``cfg.seed`` fixes it) then
    ICP; fitness 0 when it cannot run."""
    from ..global_ import global_register

    try:
        g = global_register(
            src.fine, tgt.fine, voxel_m=2.0 * cfg.voxel_m, seed=cfg.seed,
            icp_distance_m=cfg.fine_distance_m, max_iterations=cfg.relocalize_iterations,
            deterministic=True,  # one RANSAC thread: the same seed, the same poses
        )  # fmt: skip
    except RegisterInputError:
        return np.eye(4), 0.0, np.inf
    return _icp(src, tgt, g.T, cfg)


def _rgbd_step(
    src: _Frame,
    tgt: _Frame,
    init: npt.NDArray[np.float64],
    camera: CameraModel,
    cfg: OdometryParams,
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


def _normal_spread(cloud: o3d.geometry.PointCloud) -> float:
    """Smallest eigenvalue of the normals' second moment ``mean(n n^T)``: the share of surface
    orientation along the least-seen direction, 0 for one plane or a cylinder's side (a
    translation point-to-plane ICP cannot observe, Gelfand et al. 2003), 1/3 at most."""
    n = np.asarray(cloud.normals)
    if n.shape[0] == 0:
        return 0.0
    return float(np.linalg.eigvalsh(n.T @ n / n.shape[0])[0])


def _check(fitness: float, rmse: float, step: npt.NDArray[np.float64], cfg: OdometryParams) -> str:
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
