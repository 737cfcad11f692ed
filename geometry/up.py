"""The up direction of a scene: given, from a manifest, from camera poses, or estimated.

`estimate_up` finds the dominant horizontal support plane (floor, table top) by RANSAC on a
voxel-downsampled copy of the cloud, restricted to planes within ``max_tilt_deg`` of a prior
direction when the frame suggests one (``-y`` for camera optical frames, ``+z`` for ``*_z_up``
frames), and orients its normal towards the free side. `resolve_up` picks the source.
"""

from __future__ import annotations

from typing import Any

import numpy as np
import numpy.typing as npt

from ._types import Vec3, unit
from .voxel import stable_groups, voxel_keys

__all__ = ["estimate_up", "frame_prior", "pose_up", "resolve_up", "resolve_up_info"]

_CAMERA_FRAMES = ("camera", "fragment_camera")


def frame_prior(frame: str | None) -> Vec3 | None:
    """Rough up direction implied by a coordinate-frame name, or None.

    ``camera_optical`` (and other ``camera*`` frames: y points down) -> ``(0, -1, 0)``;
    names containing ``z_up`` -> ``(0, 0, 1)``; anything else -> None.
    """
    if not frame:
        return None
    name = frame.lower()
    if "z_up" in name:
        return np.array([0.0, 0.0, 1.0])
    if name.startswith(_CAMERA_FRAMES):
        return np.array([0.0, -1.0, 0.0])
    return None


def pose_up(camera_poses: npt.ArrayLike) -> Vec3:
    """Mean of the cameras' ``-y`` axes in the world frame (optical frames have y down).

    A camera pitched down by angle a gives an up vector a off the true up; use it as a prior
    (`resolve_up` refines it with the support plane), not as the answer.
    """
    T = np.asarray(camera_poses, dtype=np.float64).reshape(-1, 4, 4)
    return unit(-T[:, :3, 1].mean(axis=0), name="mean camera -y axis")


def _voxel_down(points: np.ndarray, voxel_m: float) -> np.ndarray:
    """One point (the first) per occupied voxel, in input order."""
    order, starts, _ = stable_groups(voxel_keys(points, voxel_m)[0])
    return points[np.sort(order[starts])]


_MAX_INPUT = 100_000


def _thinned(pts: np.ndarray, valid: np.ndarray | None = None) -> np.ndarray:
    """The finite rows of every k-th point (of the ``valid`` ones if given), at most ~2
    `_MAX_INPUT` of them; thinning an already thinned cloud keeps it as it is.

    A support plane's normal needs no more: every k-th point keeps the voxel occupancy (Kinect
    pixels are 2-8 mm apart at 1-4 m, the voxel of `estimate_up` is 1-5 cm).
    """
    rows = np.arange(pts.shape[0]) if valid is None else np.flatnonzero(valid)
    pts = pts[rows[:: max(1, len(rows) // _MAX_INPUT)]]
    return pts[np.isfinite(pts @ np.ones(3))]  # a sum is finite only if every term is


def _count_inliers(pts: np.ndarray, N: np.ndarray, D: np.ndarray, thr: float) -> np.ndarray:
    """Inlier count of each plane ``n . x = d`` (chunked over planes to bound memory).

    In float32, planes by rows: the points are centred (metres from their mean), so rounding
    is below 1e-6 m against thresholds of 1.5-7.5 cm.
    """
    counts = np.zeros(N.shape[0], dtype=np.int64)
    cols = np.ascontiguousarray(pts.T, dtype=np.float32)
    chunk = max(1, 4_000_000 // max(pts.shape[0], 1))
    for s in range(0, N.shape[0], chunk):
        r = N[s : s + chunk].astype(np.float32) @ cols
        r -= D[s : s + chunk, None].astype(np.float32)
        np.abs(r, out=r)
        counts[s : s + chunk] = np.count_nonzero(r < thr, axis=1)
    return counts


def _plane_ransac(
    pts: np.ndarray,
    *,
    threshold_m: float,
    prior: np.ndarray | None,
    cos_tilt: float,
    rng: np.random.Generator,
    n_hypotheses: int,
    cell_m: float,
    n_sample: int = 4000,
) -> tuple[np.ndarray, float, np.ndarray] | None:
    """Best plane (normal, d with n.x = d, inlier mask) among hypotheses within the tilt cone."""
    m = pts.shape[0]
    if m < 3:
        return None
    # Hypotheses come from a sample of at most `n_sample` points; the best are then scored
    # and refitted on all. Local triples take their two other points from the anchor's cell of
    # a coarse grid (`cell_m`): a small plane's inlier ratio is high there.
    n_samp = min(m, n_sample)
    samp = pts if n_samp == m else pts[np.sort(rng.choice(m, n_samp, replace=False))]
    order, head, size = stable_groups(voxel_keys(samp, cell_m)[0])
    cell_of = np.empty(n_samp, dtype=np.intp)
    cell_of[order] = np.repeat(np.arange(len(head)), size)
    normals: list[np.ndarray] = []
    offsets: list[np.ndarray] = []
    have = 0
    for _ in range(40):  # draw until enough hypotheses pass the tilt test
        # Half the triples are local (the anchor's coarse cell), half uniform over the cloud.
        n_draw = 2 * n_hypotheses
        anchors = rng.integers(0, n_samp, size=n_draw)
        cell = cell_of[anchors]
        pick = (rng.random((n_draw, 2)) * size[cell, None]).astype(np.intp)
        idx = np.column_stack([anchors, order[head[cell, None] + pick]])
        half = n_draw // 2
        idx[half:, 1:] = rng.integers(0, n_samp, size=(n_draw - half, 2))
        a, b, c = samp[idx[:, 0]], samp[idx[:, 1]], samp[idx[:, 2]]
        n = np.cross(b - a, c - a)
        norm = np.linalg.norm(n, axis=1)
        ok = norm > 1e-12
        n = n[ok] / norm[ok, None]
        a = a[ok]
        if prior is not None:
            keep = np.abs(n @ prior) >= cos_tilt
            n, a = n[keep], a[keep]
        normals.append(n)
        offsets.append(np.einsum("ij,ij->i", n, a))
        have += n.shape[0]
        if have >= n_hypotheses:
            break
    if have == 0:
        return None
    N = np.concatenate(normals)[:n_hypotheses]
    D = np.concatenate(offsets)[:n_hypotheses]
    # Preemptive scoring: every hypothesis on a random subset, the 16 best on all points.
    sub = samp if n_samp <= 2000 else samp[rng.choice(n_samp, 2000, replace=False)]
    rough = _count_inliers(sub, N, D, threshold_m)
    top = np.argsort(-rough, kind="stable")[:16]
    best = int(top[np.argmax(_count_inliers(pts, N[top], D[top], threshold_m))])
    normal, d = N[best], D[best]
    inl = np.abs(pts @ normal - d) < threshold_m
    for _ in range(3):  # least-squares refit on the inliers
        if inl.sum() < 3:
            break
        q = pts[inl]
        centre = q.mean(axis=0)
        q = q - centre
        normal_new = np.linalg.eigh(q.T @ q)[1][:, 0]  # least-variance direction
        if prior is not None and abs(normal_new @ prior) < cos_tilt:
            break
        normal, d = normal_new, float(normal_new @ centre)
        inl = np.abs(pts @ normal - d) < threshold_m
    return normal, float(d), inl


def estimate_up(
    points: npt.ArrayLike,
    *,
    prior: npt.ArrayLike | None = None,
    rng: np.random.Generator | int | None = 0,
    max_tilt_deg: float = 60.0,
    voxel_m: float | None = None,
    threshold_m: float | None = None,
    n_hypotheses: int = 600,
    min_inlier_fraction: float = 0.05,
    n_planes: int = 3,
    max_points: int = 20_000,
) -> tuple[Vec3 | None, dict[str, Any]]:
    """Estimate up as the normal of the dominant horizontal support plane.

    Parameters
    ----------
    points : (N, 3) array
        Metres; non-finite rows are ignored.
    prior : (3,) array, optional
        Rough up direction. Only planes whose normal is within ``max_tilt_deg`` of it compete and
        the normal is oriented to agree with it. Without a prior the largest plane wins and its
        normal is oriented so that most off-plane points lie on its positive side (a support
        below the scene).
    rng : numpy.random.Generator or int, optional
        Randomness of the RANSAC sampling (seeded: the result is reproducible).
    max_tilt_deg : float
        Largest angle between the plane normal and ``prior``. Kinect-type cameras looking down at
        a table are tilted 35-50 deg (mOSD, grabber scenes), hence the 60 deg default.
    voxel_m, threshold_m : float, optional
        Downsampling voxel and RANSAC inlier distance; default ``clip(diag / 250, 0.01, 0.05)``
        with ``diag`` the robust (1-99 %) bounding-box diagonal, and 1.5 voxels.
    n_hypotheses : int
        Plane hypotheses scored (after the tilt test).
    min_inlier_fraction : float
        A plane with fewer inliers (fraction of the downsampled points) is not a support.
    n_planes : int
        With a prior, up to this many planes are extracted in turn (inliers removed) and the
        one with the largest ``n_inliers * cos(tilt)**2`` wins.
    max_points : int
        The voxel-downsampled cloud is cut to this many random points (hypotheses are drawn
        from a sample of 4000 of them, their 16 best scored and refitted on all of them).

    Returns
    -------
    up : (3,) float64 unit vector, or None
        None when no plane qualifies (``info["reason"]`` says why).
    info : dict
        ``normal``, ``offset`` (plane ``n . x + offset = 0``, metres), ``n_inliers``,
        ``n_points_used``, ``voxel_m``, ``threshold_m``, ``tilt_from_prior_deg``, ``method``.
    """
    gen = np.random.default_rng(rng)
    pts = _thinned(np.asarray(points, dtype=np.float64).reshape(-1, 3))
    pr = None if prior is None else unit(prior, name="prior")
    info: dict[str, Any] = {"method": "RANSAC support plane", "prior": None if pr is None else
                            pr.tolist(), "max_tilt_deg": max_tilt_deg}  # fmt: skip
    if pts.shape[0] < 3:
        info["reason"] = f"{pts.shape[0]} finite points"
        return None, info
    lo, hi = np.percentile(pts, [1, 99], axis=0)
    diag = float(np.linalg.norm(hi - lo))
    vox = float(np.clip(diag / 250.0, 0.01, 0.05)) if voxel_m is None else float(voxel_m)
    thr = 1.5 * vox if threshold_m is None else float(threshold_m)
    inside = np.ones(pts.shape[0], dtype=bool)
    for j in range(3):  # column by column: numpy's all(axis=1) over 3 columns is slow
        inside &= (pts[:, j] >= lo[j] - 0.1 * diag) & (pts[:, j] <= hi[j] + 0.1 * diag)
    down = _voxel_down(pts[inside], vox)
    if down.shape[0] > max_points:
        down = down[np.sort(gen.choice(down.shape[0], max_points, replace=False))]
    centre = down.mean(axis=0)
    q = down - centre
    info.update(voxel_m=vox, threshold_m=thr, n_points_used=int(q.shape[0]))
    cos_tilt = float(np.cos(np.radians(max_tilt_deg)))
    planes = []  # (score, normal, d, n_inliers)
    remaining = np.ones(q.shape[0], dtype=bool)
    min_in = max(30, min_inlier_fraction * q.shape[0])
    for _ in range(n_planes):
        sub = np.flatnonzero(remaining)
        fit = _plane_ransac(q[sub], threshold_m=thr, prior=pr, cos_tilt=cos_tilt, rng=gen,
                            n_hypotheses=n_hypotheses, cell_m=8 * vox)  # fmt: skip
        if fit is None:
            break
        normal, d, inl = fit
        n_in = int(inl.sum())
        if n_in < min_in:
            break
        # Tilt-weighted score: of two big perpendicular planes (a table and the wall behind
        # it) the one nearer the prior is the support.
        weight = 1.0 if pr is None else float(normal @ pr) ** 2
        planes.append((n_in * weight, normal, d, n_in))
        remaining[sub[inl]] = False
        if pr is None:
            break  # without a prior the largest plane wins: the first RANSAC finds it
    if not planes:
        info["reason"] = f"no plane of at least {min_in:.0f} points within the tilt cone"
        return None, info
    _, normal, d, n_in = max(planes, key=lambda t: t[0])
    info["n_planes_compared"] = len(planes)
    if pr is not None:
        if normal @ pr < 0:
            normal, d = -normal, -d
    else:
        s = q @ normal - d
        if (s < -thr).sum() > (s > thr).sum():
            normal, d = -normal, -d
    offset = -(d + float(normal @ centre))  # n . x + offset = 0 in the caller's coordinates
    info.update(normal=normal.tolist(), offset=offset, n_inliers=n_in)
    if pr is not None:
        info["tilt_from_prior_deg"] = float(np.degrees(np.arccos(np.clip(normal @ pr, -1, 1))))
    return normal, info


def resolve_up_info(
    points: npt.ArrayLike,
    valid: npt.ArrayLike | None = None,
    *,
    up: npt.ArrayLike | str | None = None,
    frame: str | None = None,
    manifest_up: npt.ArrayLike | None = None,
    camera_poses: npt.ArrayLike | None = None,
    rng: np.random.Generator | int | None = 0,
) -> tuple[Vec3, str, dict[str, Any]]:
    """`resolve_up` plus a dict describing how the vector was obtained."""
    if isinstance(up, str):
        if up.strip().lower() != "auto":
            raise ValueError(f"up must be a 3-vector, 'auto' or None, got {up!r}")
        mode = "auto"
    elif up is not None:
        return unit(up, name="up"), "given", {"method": "given"}
    else:
        mode = "default"
    if mode == "default" and manifest_up is not None:
        return unit(manifest_up, name="manifest up_direction"), "manifest", {"method": "manifest"}
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    if valid is not None:
        pts = _thinned(pts, np.asarray(valid, dtype=bool))
    if mode == "default" and camera_poses is not None:
        prior = pose_up(camera_poses)
        est, info = estimate_up(pts, prior=prior, rng=rng, max_tilt_deg=45.0)
        info["pose_up"] = prior.tolist()
        if est is None:
            info["method"] = "mean of the cameras' -y axes"
            return prior, "camera_poses", info
        info["method"] = (
            "support plane nearest the mean of the cameras' -y axes (RANSAC on the fused cloud)"
        )
        return est, "camera_poses", info
    prior = frame_prior(frame)
    if prior is None and camera_poses is not None:
        prior = pose_up(camera_poses)
    est, info = estimate_up(pts, prior=prior, rng=rng)
    if est is not None:
        return est, "estimated", info
    fallback = prior if prior is not None else np.array([0.0, 0.0, 1.0])
    info["method"] = "default: no support plane found" + (
        ", frame prior used" if prior is not None else ", +z assumed"
    )
    return fallback, "default", info


def resolve_up(
    points: npt.ArrayLike,
    valid: npt.ArrayLike | None = None,
    *,
    up: npt.ArrayLike | str | None = None,
    frame: str | None = None,
    manifest_up: npt.ArrayLike | None = None,
    camera_poses: npt.ArrayLike | None = None,
) -> tuple[Vec3, str]:
    """Choose the scene's up vector and say where it came from.

    Parameters
    ----------
    points : (N, 3) array
        The scene, metres.
    valid : (N,) bool, optional
        Usable points (default: the finite ones).
    up : (3,) array, ``"auto"`` or None
        A 3-vector is used as given (``"given"``). ``"auto"`` estimates it from the dominant
        horizontal support plane (``"estimated"``), ignoring manifest and poses except as a prior.
        None: the manifest's vector if any (``"manifest"``), else the camera poses
        (``"camera_poses"``: the support plane nearest the mean of the cameras' ``-y`` axes, or
        that mean itself when no plane is found), else estimated with the frame's prior.
    frame : str, optional
        Coordinate-frame name (``camera_optical``, ``world_z_up``...) giving the prior.
    manifest_up : (3,) array, optional
        Up vector from a scene manifest (status known / estimated).
    camera_poses : (F, 4, 4) array, optional
        Camera-to-world poses of the frames the cloud was fused from.

    Returns
    -------
    up : (3,) float64 unit vector
    up_source : str
        ``"given"``, ``"manifest"``, ``"camera_poses"``, ``"estimated"`` or ``"default"`` (no
        plane found: the frame prior, else +z).
    """
    vec, source, _ = resolve_up_info(
        points, valid, up=up, frame=frame, manifest_up=manifest_up, camera_poses=camera_poses
    )
    return vec, source
