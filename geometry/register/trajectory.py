"""Camera trajectories: TUM text files, absolute trajectory error and relative pose error.

Conventions
-----------
* A pose is a 4x4 homogeneous **camera-to-world** transform ``T_world_camera``
  (``p_world = T @ p_camera``), metres.
* TUM format (Sturm et al., IROS 2012): one pose per line, ``timestamp tx ty tz qx qy qz qw``,
  whitespace separated; ``#`` starts a comment. ``t`` is the camera position in the world and
  ``q`` the camera-to-world rotation as a unit quaternion in **xyzw** order (scalar last, as scipy's
  ``Rotation.as_quat``).
* A pose that could not be estimated is all-NaN; the writers skip it and the error measures leave it
  out (and say how many they used).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt
from afford.errors import AffordError
from scipy.spatial.transform import Rotation

from ..io._cloud import MAX_COORD_M as _MAX_COORD_M

__all__ = [
    "AteResult",
    "RpeResult",
    "TrajectoryFormatError",
    "absolute_trajectory_error",
    "align_rigid",
    "poses_from_tum_rows",
    "read_tum",
    "relative_pose_error",
    "rotation_angle_deg",
    "tum_rows_from_poses",
    "write_tum",
]

Poses = npt.NDArray[np.float64]  # (N, 4, 4) camera-to-world


class TrajectoryFormatError(AffordError):
    """A trajectory file or array is malformed; the message names the file and line."""


def tum_rows_from_poses(timestamps: npt.ArrayLike, poses: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Convert camera-to-world poses to TUM rows ``timestamp tx ty tz qx qy qz qw``.

    Parameters
    ----------
    timestamps : (N,) float
        Seconds (or frame indices when there are no time stamps).
    poses : (N, 4, 4) float
        Camera-to-world transforms; all-NaN poses (not estimated) are dropped.

    Returns
    -------
    (M, 8) float64
        One row per finite pose, quaternion in xyzw order.
    """
    ts = np.asarray(timestamps, dtype=np.float64).reshape(-1)
    T = _as_poses(poses, name="poses")
    if ts.shape[0] != T.shape[0]:
        raise TrajectoryFormatError(f"{ts.shape[0]} timestamps for {T.shape[0]} poses")
    keep = np.isfinite(T).all(axis=(1, 2))
    T, ts = T[keep], ts[keep]
    if T.shape[0] == 0:
        return np.zeros((0, 8))
    q = Rotation.from_matrix(T[:, :3, :3]).as_quat()  # xyzw
    return np.column_stack([ts, T[:, :3, 3], q])


def poses_from_tum_rows(rows: npt.ArrayLike) -> tuple[npt.NDArray[np.float64], Poses]:
    """Inverse of :func:`tum_rows_from_poses`: ``(timestamps (N,), poses (N, 4, 4))``."""
    r = np.asarray(rows, dtype=np.float64).reshape(-1, 8)
    T = np.tile(np.eye(4), (r.shape[0], 1, 1))
    if r.shape[0]:
        T[:, :3, :3] = Rotation.from_quat(r[:, 4:8]).as_matrix()
        T[:, :3, 3] = r[:, 1:4]
    return r[:, 0].copy(), T


def write_tum(path: str | Path, timestamps: npt.ArrayLike, poses: npt.ArrayLike) -> int:
    """Write a TUM trajectory file; return the number of poses written (NaN poses are skipped)."""
    rows = tum_rows_from_poses(timestamps, poses)
    header = "# timestamp tx ty tz qx qy qz qw (camera-to-world, metres, quaternion xyzw)"
    np.savetxt(path, rows, fmt="%.9f", header=header, comments="")
    return int(rows.shape[0])


def read_tum(path: str | Path) -> tuple[npt.NDArray[np.float64], Poses]:
    """Read a TUM trajectory file.

    Returns
    -------
    timestamps : (N,) float64
    poses : (N, 4, 4) float64
        Camera-to-world transforms.

    Raises
    ------
    TrajectoryFormatError
        Naming the file and line of a row that does not hold 8 numbers or whose quaternion is not
        a unit-normalisable vector.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exc:
        raise TrajectoryFormatError(f"{path}: cannot read ({exc.strerror})") from None
    except UnicodeDecodeError as exc:
        raise TrajectoryFormatError(f"{path}: not UTF-8 text (byte {exc.start})") from None
    rows = []
    for lineno, line in enumerate(text.splitlines(), start=1):
        s = line.split("#", 1)[0].replace(",", " ").split()
        if not s:
            continue
        if len(s) != 8:
            raise TrajectoryFormatError(
                f"{path}:{lineno}: expected 8 values 'timestamp tx ty tz qx qy qz qw', got {len(s)}"
            )
        try:
            vals = [float(v) for v in s]
        except ValueError:
            raise TrajectoryFormatError(
                f"{path}:{lineno}: not a number in {line.strip()!r}"
            ) from None
        if not np.isfinite(vals).all():
            raise TrajectoryFormatError(f"{path}:{lineno}: non-finite value in {line.strip()!r}")
        if max(abs(v) for v in vals[1:4]) > _MAX_COORD_M:
            raise TrajectoryFormatError(
                f"{path}:{lineno}: position beyond {_MAX_COORD_M:g} m (corrupt trajectory?)"
            )
        qn = math.hypot(*vals[4:8])  # no overflow for huge components, unlike a sum of squares
        if not 1e-6 < qn < 1e6:
            raise TrajectoryFormatError(
                f"{path}:{lineno}: quaternion qx qy qz qw has norm {qn:.3g}, not a rotation "
                "(a zero quaternion?)"
            )
        rows.append(vals)
    return poses_from_tum_rows(np.array(rows).reshape(-1, 8))


def align_rigid(source: npt.ArrayLike, target: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """Least-squares rigid transform (rotation + translation, **no scale**) from source to target.

    Horn / Umeyama closed form [1]_ with the reflection guard: minimises
    ``sum ||target_i - (R source_i + t)||²``.

    Parameters
    ----------
    source, target : (N, 3) float
        Corresponding points, N >= 3 (not all collinear for a unique answer).

    Returns
    -------
    (4, 4) float64
        ``T`` with ``target ≈ T @ source``.

    References
    ----------
    .. [1] S. Umeyama, "Least-squares estimation of transformation parameters between two point
           patterns", IEEE TPAMI 13(4), 1991.
    """
    a = np.asarray(source, dtype=np.float64).reshape(-1, 3)
    b = np.asarray(target, dtype=np.float64).reshape(-1, 3)
    if a.shape != b.shape or a.shape[0] < 1:
        raise ValueError(f"align_rigid: need matching (N, 3) arrays, got {a.shape} and {b.shape}")
    ma, mb = a.mean(axis=0), b.mean(axis=0)
    H = (a - ma).T @ (b - mb)
    U, _, Vt = np.linalg.svd(H)
    d = np.sign(np.linalg.det(Vt.T @ U.T)) or 1.0
    R = Vt.T @ np.diag([1.0, 1.0, d]) @ U.T
    T = np.eye(4)
    T[:3, :3] = R
    T[:3, 3] = mb - R @ ma
    return T


@dataclass(frozen=True, slots=True)
class AteResult:
    """Absolute trajectory error of the camera positions after rigid alignment.

    Attributes
    ----------
    rmse_m, mean_m, median_m, max_m : float
        Statistics of ``||p_gt - (T_align @ p_est)||`` over the used poses, metres.
    n_poses : int
        Poses used (both estimate and ground truth finite).
    T_align : (4, 4) float64
        Rigid transform applied to the estimate (``gt ≈ T_align @ est``); identity if not aligned.
    """

    rmse_m: float
    mean_m: float
    median_m: float
    max_m: float
    n_poses: int
    T_align: npt.NDArray[np.float64]


def absolute_trajectory_error(
    estimate: npt.ArrayLike, ground_truth: npt.ArrayLike, *, align: bool = True
) -> AteResult:
    """ATE (Sturm et al. 2012) of associated camera-to-world poses.

    Parameters
    ----------
    estimate, ground_truth : (N, 4, 4) float
        Poses of the same N frames; pairs where either is non-finite are left out.
    align : bool
        Rigidly align the estimated positions to the ground truth first (Horn/Umeyama, no scale).
    """
    E, G = _paired(estimate, ground_truth)
    pe, pg = E[:, :3, 3], G[:, :3, 3]
    T = align_rigid(pe, pg) if align and len(pe) >= 3 else np.eye(4)
    err = np.linalg.norm(pg - (pe @ T[:3, :3].T + T[:3, 3]), axis=1)
    return AteResult(
        rmse_m=float(np.sqrt(np.mean(err**2))),
        mean_m=float(err.mean()),
        median_m=float(np.median(err)),
        max_m=float(err.max()),
        n_poses=len(err),
        T_align=T,
    )


@dataclass(frozen=True, slots=True)
class RpeResult:
    """Relative pose error over frame steps of ``delta``.

    Attributes
    ----------
    trans_rmse_m, trans_mean_m, trans_max_m : float
        Translation part of ``inv(inv(G_i) G_j) inv(E_i) E_j``, metres per step.
    rot_rmse_deg, rot_mean_deg, rot_max_deg : float
        Its rotation angle, degrees per step.
    n_pairs : int
        Pairs used (all four poses finite).
    delta : int
        Step in frames (index positions in the given arrays).
    """

    trans_rmse_m: float
    trans_mean_m: float
    trans_max_m: float
    rot_rmse_deg: float
    rot_mean_deg: float
    rot_max_deg: float
    n_pairs: int
    delta: int


def relative_pose_error(
    estimate: npt.ArrayLike, ground_truth: npt.ArrayLike, *, delta: int = 1
) -> RpeResult:
    """RPE (Sturm et al. 2012) between frames ``i`` and ``i + delta``; alignment-free."""
    E = _as_poses(estimate, name="estimate")
    G = _as_poses(ground_truth, name="ground_truth")
    if E.shape != G.shape:
        raise ValueError(f"estimate {E.shape} and ground truth {G.shape} differ in length")
    if delta < 1 or delta >= len(E):
        raise ValueError(f"delta={delta}: need 1 <= delta < {len(E)}")
    Ei, Ej, Gi, Gj = E[:-delta], E[delta:], G[:-delta], G[delta:]
    ok = np.isfinite(Ei).all((1, 2)) & np.isfinite(Ej).all((1, 2))
    ok &= np.isfinite(Gi).all((1, 2)) & np.isfinite(Gj).all((1, 2))
    if not ok.any():
        raise ValueError("relative_pose_error: no pair of finite poses")
    rel_e = _inv(Ei[ok]) @ Ej[ok]
    rel_g = _inv(Gi[ok]) @ Gj[ok]
    D = _inv(rel_g) @ rel_e
    t = np.linalg.norm(D[:, :3, 3], axis=1)
    r = rotation_angle_deg(D[:, :3, :3])
    return RpeResult(
        trans_rmse_m=float(np.sqrt(np.mean(t**2))),
        trans_mean_m=float(t.mean()),
        trans_max_m=float(t.max()),
        rot_rmse_deg=float(np.sqrt(np.mean(r**2))),
        rot_mean_deg=float(r.mean()),
        rot_max_deg=float(r.max()),
        n_pairs=int(ok.sum()),
        delta=int(delta),
    )


def rotation_angle_deg(R: npt.ArrayLike) -> npt.NDArray[np.float64] | float:
    """Rotation angle (degrees, in [0, 180]) of one (3, 3) or a stack (..., 3, 3) of rotations."""
    R = np.asarray(R, dtype=np.float64)
    # scipy projects onto SO(3) first: arccos of the trace is off by ~0.8 deg for rotations that
    # are orthonormal only to 1e-4 (7-Scenes ground truth is)
    mag = Rotation.from_matrix(R.reshape(-1, 3, 3)).magnitude()
    return np.degrees(mag).reshape(R.shape[:-2]) if R.ndim > 2 else float(np.degrees(mag[0]))


def _inv(T: Poses) -> Poses:
    out = np.zeros_like(T)
    Rt = np.swapaxes(T[..., :3, :3], -1, -2)
    out[..., :3, :3] = Rt
    out[..., :3, 3] = -(Rt @ T[..., :3, 3, None])[..., 0]
    out[..., 3, 3] = 1.0
    return out


def _as_poses(poses: npt.ArrayLike, *, name: str) -> Poses:
    T = np.asarray(poses, dtype=np.float64)
    if T.ndim != 3 or T.shape[1:] != (4, 4):
        raise ValueError(f"{name}: expected (N, 4, 4) poses, got shape {T.shape}")
    return T


def _paired(estimate: npt.ArrayLike, ground_truth: npt.ArrayLike) -> tuple[Poses, Poses]:
    E = _as_poses(estimate, name="estimate")
    G = _as_poses(ground_truth, name="ground_truth")
    if E.shape != G.shape:
        raise ValueError(f"estimate {E.shape} and ground truth {G.shape} differ in length")
    ok = np.isfinite(E).all((1, 2)) & np.isfinite(G).all((1, 2))
    if not ok.any():
        raise ValueError("no frame has both an estimated and a ground-truth pose")
    return E[ok], G[ok]
