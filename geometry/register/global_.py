"""Global registration of two clouds without an initial guess: FPFH + RANSAC, then ICP.

Convention: the result ``T`` maps source points onto the reference, ``p_ref = T @ p_src``
(homogeneous), as the 3DMatch / GeoTransformer ground truth ``ref = T @ src``.

Determinism: open3d's RANSAC draws from a global generator seeded by ``open3d.utility.random.seed``
and runs its trials on OpenMP threads, so with more than one thread the trial order (and thus the
answer, slightly) changes from run to run even with the same seed: five runs on the 3DMatch pair
with seed 7 gave RANSAC fitness 0.463 once and 0.482 four times, final transforms differing by up to
2.5 mm. ``deterministic=True`` runs the RANSAC on one thread (about 1.4x slower on 2 cores) and
then gave the same transform to 1e-15 in all five runs.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
import open3d as o3d

from .._types import as_points
from ._cloud import RegisterInputError, to_o3d

__all__ = ["GlobalRegistration", "global_register", "preprocess_fpfh"]

_reg = o3d.pipelines.registration


@dataclass(frozen=True, slots=True)
class GlobalRegistration:
    """Result of :func:`global_register`.

    Attributes
    ----------
    T : (4, 4) float64
        ``p_ref = T @ p_src``.
    fitness : float, in [0, 1]
        Fraction of (downsampled) source points with a reference point within ``icp_distance_m``
        after refinement: an overlap estimate, not a confidence.
    inlier_rmse_m : float
        RMS distance of those inlier pairs, metres.
    ransac_fitness : float
        The same fraction after RANSAC, before ICP (at the RANSAC distance).
    n_correspondences : int
        Inlier pairs after refinement.
    voxel_m : float
        Voxel size used for the features.
    """

    T: npt.NDArray[np.float64]
    fitness: float
    inlier_rmse_m: float
    ransac_fitness: float
    n_correspondences: int
    voxel_m: float


def preprocess_fpfh(
    cloud: o3d.geometry.PointCloud, *, voxel_m: float
) -> tuple[o3d.geometry.PointCloud, o3d.pipelines.registration.Feature]:
    """Voxel-downsample, estimate normals (radius 2 voxels) and FPFH features (radius 5 voxels)."""
    down = cloud.voxel_down_sample(voxel_m)
    down.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.0 * voxel_m, max_nn=30))
    feat = _reg.compute_fpfh_feature(
        down, o3d.geometry.KDTreeSearchParamHybrid(radius=5.0 * voxel_m, max_nn=100)
    )
    return down, feat


def global_register(
    source: npt.ArrayLike | o3d.geometry.PointCloud,
    reference: npt.ArrayLike | o3d.geometry.PointCloud,
    *,
    voxel_m: float = 0.05,
    seed: int = 0,
    max_iterations: int = 100_000,
    confidence: float = 0.999,
    icp_distance_m: float | None = None,
    deterministic: bool = False,
) -> GlobalRegistration:
    """Register ``source`` onto ``reference`` without an initial guess.

    FPFH features [1]_ on ``voxel_m`` downsampled clouds, RANSAC over mutual feature matches
    (3-point samples, edge-length and distance checkers) [2]_, then point-to-plane ICP (see
    ``icp_distance_m``).

    Parameters
    ----------
    source, reference : (N, 3) float arrays (metres) or open3d point clouds
        NaN rows are dropped.
    voxel_m : float, > 0
        Feature voxel size. 5 cm suits room-scale fragments at ~1 cm spacing.
    seed : int
        Seed for open3d's RANSAC generator (see the module note on threads).
    max_iterations, confidence : int, float
        RANSAC stopping criteria.
    icp_distance_m : float, optional
        Final ICP correspondence distance, metres; default ``0.3 * voxel_m`` (a first pass runs at
        twice that). ICP runs on the clouds downsampled at ``0.2 * voxel_m``.
    deterministic : bool
        Run RANSAC on one thread so that the same seed gives the same answer.

    Returns
    -------
    GlobalRegistration

    References
    ----------
    .. [1] R. B. Rusu, N. Blodow, M. Beetz, "Fast Point Feature Histograms (FPFH) for 3D
           registration", ICRA 2009.
    .. [2] Q.-Y. Zhou, J. Park, V. Koltun, "Open3D: A modern library for 3D data processing",
           arXiv:1801.09847 (global registration pipeline).
    """
    if not voxel_m > 0:
        raise RegisterInputError(f"voxel_m must be > 0, got {voxel_m}")
    src = _cloud(source, "source")
    ref = _cloud(reference, "reference")
    src_d, src_f = preprocess_fpfh(src, voxel_m=voxel_m)
    ref_d, ref_f = preprocess_fpfh(ref, voxel_m=voxel_m)
    if len(src_d.points) < 3 or len(ref_d.points) < 3:
        raise RegisterInputError(
            f"too few points after {voxel_m} m voxel downsampling "
            f"(source {len(src_d.points)}, reference {len(ref_d.points)})"
        )
    dist = 1.5 * voxel_m
    o3d.utility.random.seed(int(seed))
    threads = o3d.utility.get_max_threads()
    if deterministic:
        o3d.utility.set_max_threads(1)
    try:
        ransac = _reg.registration_ransac_based_on_feature_matching(
            src_d,
            ref_d,
            src_f,
            ref_f,
            True,
            dist,
            _reg.TransformationEstimationPointToPoint(False),
            3,
            [
                _reg.CorrespondenceCheckerBasedOnEdgeLength(0.9),
                _reg.CorrespondenceCheckerBasedOnDistance(dist),
            ],
            _reg.RANSACConvergenceCriteria(int(max_iterations), float(confidence)),
        )
    finally:
        if deterministic:
            o3d.utility.set_max_threads(threads)
    T = np.asarray(ransac.transformation, dtype=np.float64).copy()
    # refinement: point-to-plane ICP at 2 d then d, d = 0.3 voxel, on 0.2-voxel clouds
    fine_voxel = 0.2 * voxel_m
    src_f2 = src.voxel_down_sample(fine_voxel)
    ref_f2 = ref.voxel_down_sample(fine_voxel)
    for c in (src_f2, ref_f2):
        c.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=2.0 * voxel_m, max_nn=30))
    icp_d = float(icp_distance_m) if icp_distance_m else 0.3 * voxel_m
    crit = _reg.ICPConvergenceCriteria(max_iteration=50)
    r = _reg.registration_icp(
        src_f2, ref_f2, 2.0 * icp_d, T, _reg.TransformationEstimationPointToPlane(), crit
    )
    r = _reg.registration_icp(
        src_f2, ref_f2, icp_d, r.transformation, _reg.TransformationEstimationPointToPlane(), crit
    )
    return GlobalRegistration(
        T=np.asarray(r.transformation, dtype=np.float64).copy(),
        fitness=float(r.fitness),
        inlier_rmse_m=float(r.inlier_rmse),
        ransac_fitness=float(ransac.fitness),
        n_correspondences=len(r.correspondence_set),
        voxel_m=float(voxel_m),
    )


def _cloud(x: npt.ArrayLike | o3d.geometry.PointCloud, name: str) -> o3d.geometry.PointCloud:
    if isinstance(x, o3d.geometry.PointCloud):
        pts = np.asarray(x.points)
    else:
        pts = np.asarray(x, dtype=np.float64)
        if pts.ndim != 2 or pts.shape[1] != 3:
            raise RegisterInputError(f"{name}: expected an (N, 3) cloud, got shape {pts.shape}")
    pts = pts[np.isfinite(pts).all(axis=1)]
    try:
        pts = as_points(pts, name=name)
    except ValueError as exc:
        raise RegisterInputError(str(exc)) from None
    return to_o3d(pts)
