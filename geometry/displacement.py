"""How far a primitive moved between a before and an after scan (validation strategy 3).

Kaiser et al. (Humanoids 2015, Sec. III-B, strategy 3) push an object and check that it moved.
We measure that from two scans:

1. Bring the after scan into the before scan's frame: given (same camera, ``T_before_after``)
   or by :func:`afford.geometry.register.global_register` (FPFH + RANSAC + ICP), refined by ICP
   on the static surroundings of the primitive (the region ``max_motion_m`` around it, without
   the primitive), so that a registration error elsewhere in the room does not read as motion.
2. Drop after-scan points explained by the static surroundings (within ``match_m`` of a
   before-scan point that is not the primitive, and nearer to it than to the primitive).
3. Trimmed point-to-point ICP of the primitive's before points onto what is left, from the
   identity, with the correspondence distance shrinking from ``max_motion_m`` to ``match_m``.
4. The displacement is that rigid motion applied to the primitive's centroid: along the push
   direction when one is given, else its length.

The primitive counts as not found when less than ``min_fitness`` of its points have an after
point within ``match_m`` (it left the view, was occluded, or moved more than ``max_motion_m``).
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt
from afford.errors import AffordError
from scipy.spatial import cKDTree

from ._types import Indices, Points

__all__ = [
    "DisplacementInputError",
    "DisplacementMeasurement",
    "primitive_displacement",
    "primitive_points",
]


class DisplacementInputError(AffordError):
    """Scans or primitive points that cannot be compared."""


@dataclass(frozen=True, slots=True)
class DisplacementMeasurement:
    """A primitive's displacement between two scans (metres, the before scan's frame)."""

    displacement_m: float
    """Along the push direction when one was given, else the length of ``vector_m``."""
    vector_m: tuple[float, float, float]
    n_points: int
    """Primitive points in the before scan."""
    fitness: float
    """Fraction of them with an after-scan point within ``match_m`` once moved."""
    rmse_m: float
    registration: str
    """``"given"`` or ``"global"``."""
    registration_fitness: float | None = None
    problem: str | None = None
    """Why the measurement cannot be used (primitive not found, ...), else None."""


def _kabsch(a: np.ndarray, b: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """R, t minimising ``|R a + t - b|`` over paired rows."""
    ca, cb = a.mean(axis=0), b.mean(axis=0)
    H = (a - ca).T @ (b - cb)
    U, _, Vt = np.linalg.svd(H)
    D = np.diag([1.0, 1.0, np.sign(np.linalg.det(Vt.T @ U.T))])
    R = Vt.T @ D @ U.T
    return R, cb - R @ ca


def _icp(
    src: np.ndarray, dst_tree: cKDTree, dst: np.ndarray, distances_m: list[float]
) -> tuple[np.ndarray, np.ndarray]:
    """Trimmed point-to-point ICP of ``src`` onto ``dst`` over a shrinking distance schedule."""
    R, t = np.eye(3), np.zeros(3)
    for dist in distances_m:
        for _ in range(15):
            moved = src @ R.T + t
            d, j = dst_tree.query(moved, distance_upper_bound=dist)
            ok = np.isfinite(d)
            if ok.sum() < 6:
                break
            dR, dt = _kabsch(moved[ok], dst[j[ok]])
            R, t = dR @ R, dR @ t + dt
            if np.linalg.norm(dt) < 1e-5 and abs(np.trace(dR) - 3.0) < 1e-9:
                break
    return R, t


def _thin(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One point (the first) per ``voxel_m`` cell: ICP and matching at the sensor's scale."""
    if points.shape[0] == 0:
        return points
    keys = np.floor((points - points.min(axis=0)) / voxel_m).astype(np.int64)
    _, first = np.unique(keys, axis=0, return_index=True)
    return points[np.sort(first)]


def _in_box(points: np.ndarray, lo: np.ndarray, hi: np.ndarray) -> np.ndarray:
    return np.all((points >= lo) & (points <= hi), axis=1)


def primitive_displacement(
    before: npt.ArrayLike,
    inliers: npt.ArrayLike,
    after: npt.ArrayLike,
    *,
    direction: npt.ArrayLike | None = None,
    T_before_after: npt.ArrayLike | None = None,
    register: bool = False,
    max_motion_m: float = 0.3,
    match_m: float = 0.01,
    min_fitness: float = 0.5,
    register_voxel_m: float = 0.05,
    seed: int = 0,
) -> DisplacementMeasurement:
    """Displacement of one primitive between two scans (see the module text).

    Parameters
    ----------
    before, after : (N, 3), (M, 3) float arrays
        The two scans, metres; NaN rows are dropped.
    inliers : (K,) int indices or (N,) bool mask into ``before``
        The primitive's points in the before scan.
    direction : (3,) array, optional
        Push direction (before frame); the displacement is measured along it.
    T_before_after : (4, 4) array, optional
        ``p_before = T @ p_after`` when known; with ``register=True`` it is estimated by
        global registration instead. Default: the scans share one frame.
    max_motion_m, match_m : float
        Largest motion looked for; point match distance (about 2-3 sensor noise σ).

    Returns
    -------
    DisplacementMeasurement
    """
    P = np.asarray(before, dtype=np.float64)
    Q = np.asarray(after, dtype=np.float64)
    if P.ndim != 2 or P.shape[1] != 3 or Q.ndim != 2 or Q.shape[1] != 3:
        raise DisplacementInputError(
            f"before, after: expected (N, 3) arrays, got {P.shape}, {Q.shape}"
        )
    idx = np.asarray(inliers)
    mask = np.zeros(P.shape[0], dtype=bool)
    if idx.dtype == bool:
        if idx.shape != (P.shape[0],):
            raise DisplacementInputError(
                f"inliers: a mask needs {P.shape[0]} entries, got {idx.shape}"
            )
        mask = idx.copy()
    else:
        if idx.size and (idx.min() < 0 or idx.max() >= P.shape[0]):
            raise DisplacementInputError(f"inliers: indices outside 0..{P.shape[0] - 1}")
        mask[idx.astype(np.intp)] = True
    finite = np.isfinite(P).all(axis=1)
    obj = P[mask & finite]
    bg = P[~mask & finite]
    Q = Q[np.isfinite(Q).all(axis=1)]
    if Q.shape[0] == 0:
        raise DisplacementInputError("after scan: no finite points")
    if obj.shape[0] < 20:
        raise DisplacementInputError(f"primitive points: {obj.shape[0]}, need >= 20")
    reg_kind, reg_fit = "given", None
    if register:
        from afford.geometry.register import global_register

        reg = global_register(Q, P[finite], voxel_m=register_voxel_m, seed=seed, deterministic=True)
        T = reg.T
        reg_kind, reg_fit = "global", float(reg.fitness)
    elif T_before_after is not None:
        T = np.asarray(T_before_after, dtype=np.float64).reshape(4, 4)
    else:
        T = None
    if T is not None:
        Q = Q @ T[:3, :3].T + T[:3, 3]
    lo, hi = obj.min(axis=0) - max_motion_m, obj.max(axis=0) + max_motion_m
    bg = _thin(bg[_in_box(bg, lo, hi)], match_m / 2)
    Qr = _thin(Q[_in_box(Q, lo, hi)], match_m / 2)
    n_obj = obj.shape[0]
    obj = _thin(obj, match_m / 4)
    if Qr.shape[0] < 6:
        return _not_found(obj, reg_kind, reg_fit, "no after-scan points near the primitive")
    o_tree = cKDTree(obj)
    if bg.shape[0] >= 20 and T is not None:  # refine on the static surroundings
        bg_tree = cKDTree(bg)
        R, t = _icp(Qr, bg_tree, bg, [4 * match_m, 2 * match_m, match_m])
        Qr = Qr @ R.T + t
    if bg.shape[0]:
        d_bg, _ = cKDTree(bg).query(Qr, distance_upper_bound=match_m)
        d_o, _ = o_tree.query(Qr, distance_upper_bound=match_m)
        Qr = Qr[~(np.isfinite(d_bg) & (d_bg < d_o))]
    if Qr.shape[0] < 6:
        return _not_found(
            obj, reg_kind, reg_fit, "the after scan has nothing but static points there"
        )
    q_tree = cKDTree(Qr)
    sched = [max_motion_m, max_motion_m / 2, max_motion_m / 4, 4 * match_m, 2 * match_m, match_m]
    R, t = _icp(obj, q_tree, Qr, [d for d in sched if d >= match_m])
    d, _ = q_tree.query(obj @ R.T + t, distance_upper_bound=match_m)
    ok = np.isfinite(d)
    fitness = float(ok.mean())
    rmse = float(np.sqrt(np.mean(d[ok] ** 2))) if ok.any() else math.nan
    c = obj.mean(axis=0)
    v = R @ c + t - c
    if direction is not None:
        u = np.asarray(direction, dtype=np.float64).reshape(3)
        u = u / np.linalg.norm(u)
        along = float(v @ u)
    else:
        along = float(np.linalg.norm(v))
    problem = None
    if fitness < min_fitness:
        problem = (
            f"primitive not found in the after scan: {100 * fitness:.0f} % of its "
            f"{n_obj} points matched within {match_m:g} m (need {100 * min_fitness:.0f} %)"
        )
    return DisplacementMeasurement(
        displacement_m=along,
        vector_m=(float(v[0]), float(v[1]), float(v[2])),
        n_points=n_obj,
        fitness=fitness,
        rmse_m=rmse,
        registration=reg_kind,
        registration_fitness=reg_fit,
        problem=problem,
    )


def _not_found(obj: Points, reg_kind: str, reg_fit: float | None, why: str):
    return DisplacementMeasurement(
        displacement_m=math.nan,
        vector_m=(math.nan, math.nan, math.nan),
        n_points=int(obj.shape[0]),
        fitness=0.0,
        rmse_m=math.nan,
        registration=reg_kind,
        registration_fitness=reg_fit,
        problem=f"primitive not found in the after scan: {why}",
    )


def primitive_points(
    points: npt.ArrayLike, primitive: Mapping[str, Any], *, threshold_m: float = 0.02
) -> Indices:
    """Indices of ``points`` on one primitive as ``afford.extract/1`` describes it
    (``{"type", "params": {...}}``): within ``threshold_m`` of its surface and inside its
    extent (plane rectangle, cylinder length, each grown by ``threshold_m``)."""
    P = np.asarray(points, dtype=np.float64)
    kind = primitive.get("type")
    prm = primitive.get("params", primitive)
    with np.errstate(invalid="ignore"):
        if kind == "plane":
            n = np.asarray(prm["normal"], float)
            c = np.asarray(prm["centroid"], float)
            ax = np.asarray(prm["axes"], float)
            ext = np.asarray(prm["extent"], float)
            rel = P - c
            near = np.abs(rel @ n) <= threshold_m
            inside = np.all(np.abs(rel @ ax.T) <= ext / 2 + threshold_m, axis=1)
            ok = near & inside
        elif kind == "cylinder":
            a = np.asarray(prm["axis"], float)
            c = np.asarray(prm["center"], float)
            rel = P - c
            along = rel @ a
            radial = np.linalg.norm(rel - along[:, None] * a, axis=1)
            ok = (np.abs(radial - prm["radius"]) <= threshold_m) & (
                np.abs(along) <= prm["length"] / 2 + threshold_m
            )
        elif kind == "sphere":
            c = np.asarray(prm["center"], float)
            ok = np.abs(np.linalg.norm(P - c, axis=1) - prm["radius"]) <= threshold_m
        else:
            raise DisplacementInputError(f"primitive: unknown type {kind!r}")
    return np.flatnonzero(ok & np.isfinite(P).all(axis=1))
