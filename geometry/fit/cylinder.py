"""Cylinder model for RANSAC: hypotheses from 2 oriented points, residuals, geometric refit.

Parameters are ``(axis (3,) unit, point (3,) on the axis, radius)``. The axis of a hypothesis is
the cross product of the two sample normals and the axis point the intersection of the normal
lines projected onto the plane orthogonal to it (Schnabel, Wahl & Klein, "Efficient RANSAC for
Point-Cloud Shape Detection", CGF 2007).
"""

from __future__ import annotations

import numpy as np
from scipy.optimize import least_squares

N_SAMPLES = 2
NAME = "cylinder"


def _orthonormal(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.where(np.abs(axis[..., :1]) < 0.9, [1.0, 0.0, 0.0], [0.0, 1.0, 0.0])
    u = np.cross(axis, helper)
    u /= np.maximum(np.linalg.norm(u, axis=-1, keepdims=True), 1e-12)  # zero axis: rejected later
    return u, np.cross(axis, u)


def from_samples(
    p: np.ndarray, n: np.ndarray, cos_tol: float, radius_range: tuple[float, float]
) -> tuple[dict, np.ndarray]:
    """K cylinder hypotheses from (K, 2, 3) oriented samples; implausible ones flagged False."""
    axis = np.cross(n[:, 0], n[:, 1])
    length = np.linalg.norm(axis, axis=1)
    ok = length > 0.05  # normals nearly parallel: no axis
    axis = axis / np.where(ok, length, 1.0)[:, None]
    u, v = _orthonormal(axis)
    # 2-D lines p_i + t n_i in the (u, v) plane; solve p0 + t0 n0 = p1 + t1 n1
    p2 = np.stack([np.einsum("ksj,kj->ks", p, u), np.einsum("ksj,kj->ks", p, v)], axis=-1)
    n2 = np.stack([np.einsum("ksj,kj->ks", n, u), np.einsum("ksj,kj->ks", n, v)], axis=-1)
    a = np.stack([n2[:, 0], -n2[:, 1]], axis=-1)  # (K, 2, 2) columns n0, -n1
    det = a[:, 0, 0] * a[:, 1, 1] - a[:, 0, 1] * a[:, 1, 0]
    ok &= np.abs(det) > 1e-9
    det = np.where(np.abs(det) > 1e-9, det, 1.0)
    rhs = p2[:, 1] - p2[:, 0]
    t0 = (rhs[:, 0] * a[:, 1, 1] - rhs[:, 1] * a[:, 0, 1]) / det
    t1 = (a[:, 0, 0] * rhs[:, 1] - a[:, 1, 0] * rhs[:, 0]) / det
    centre2 = p2[:, 0] + t0[:, None] * n2[:, 0]
    r0, r1 = np.abs(t0), np.abs(t1)
    radius = 0.5 * (r0 + r1)
    ok &= np.abs(r0 - r1) <= 0.2 * radius + 1e-3
    ok &= (radius >= radius_range[0]) & (radius <= radius_range[1])
    point = centre2[:, :1] * u + centre2[:, 1:] * v
    along = np.einsum("kj,kj->k", p[:, 0], axis)
    point = point + along[:, None] * axis
    del cos_tol  # sample normals are radial by construction of the axis
    return {"axis": axis, "point": point, "radius": radius}, ok


def residuals(
    params: dict, points: np.ndarray, normals: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distances (K, M) to the cylinder surfaces and |cos| of normal vs radial direction.

    Expanded into matrix products (|v|² − (v·a)² with v = p − c, and the radial·normal term
    likewise), so K hypotheses over M points cost a few BLAS calls and no (K, M, 3) array.
    """
    axis, point, radius = params["axis"], params["point"], params["radius"]
    pa = axis @ points.T  # (K, M) p·a
    ca = np.einsum("kj,kj->k", point, axis)[:, None]  # (K, 1) c·a
    along = pa - ca  # v·a
    sq = (points * points).sum(axis=1)[None, :] - 2.0 * (point @ points.T)
    sq += (point * point).sum(axis=1)[:, None]  # |v|²
    rho = np.sqrt(np.maximum(sq - along**2, 0.0))
    dist = np.abs(rho - radius[:, None])
    vn = (normals * points).sum(axis=1)[None, :] - point @ normals.T  # v·n
    an = axis @ normals.T  # a·n
    cos = np.abs(vn - along * an) / np.maximum(rho, 1e-12)
    return dist, cos


def _solution(x, a0, u0, v0, centre, params: dict) -> dict:
    """The cylinder of a refit's solution vector (axis tilt along u0, v0; axis point shift
    in their plane; radius), or the starting ``params`` if it is degenerate."""
    axis = a0 + x[0] * u0 + x[1] * v0
    axis /= np.linalg.norm(axis)
    radius = float(x[4])
    if not np.isfinite(radius) or radius <= 0 or not np.isfinite(axis).all():
        return params
    return {"axis": axis, "point": centre + x[2] * u0 + x[3] * v0, "radius": radius}


def refine(
    points: np.ndarray, normals: np.ndarray, params: dict, *, max_points: int = 1500
) -> dict:
    """Geometric least-squares refit (axis, axis point, radius) on the inliers (unbatched).

    The loss is soft L1 at the scale of the starting residuals (robust to clutter).
    Parameters: the axis tilts from the hypothesis axis a0 along a fixed basis (u0, v0) of the
    plane orthogonal to it, and the axis point moves in that plane, so each residual evaluation
    is a handful of vector operations.
    """
    if len(points) > max_points:
        idx = np.random.default_rng(0).choice(len(points), max_points, replace=False)
        points = points[idx]
    a0 = np.asarray(params["axis"], dtype=np.float64)
    centre = params["point"] + ((points - params["point"]) @ a0).mean() * a0
    u0, v0 = _orthonormal(a0)
    local = points - centre
    x0 = np.array([0.0, 0.0, 0.0, 0.0, params["radius"]])  # start at the hypothesis

    def fun(x: np.ndarray) -> np.ndarray:
        axis = a0 + x[0] * u0 + x[1] * v0
        axis = axis / np.sqrt(axis @ axis)
        vec = local - (x[2] * u0 + x[3] * v0)
        along = vec @ axis
        rho2 = np.einsum("ij,ij->i", vec, vec) - along * along
        return np.sqrt(np.maximum(rho2, 0.0)) - x[4]

    def jac(x: np.ndarray) -> np.ndarray:
        # rho = |vec - (vec.a) a|: d rho / d a = -(vec.a) e (e the unit radial direction, which
        # is orthogonal to a), d a / d x0 = (I - a a^T) u0 / |a_raw|; d rho / d shift = -e.
        raw = a0 + x[0] * u0 + x[1] * v0
        norm = np.sqrt(raw @ raw)
        axis = raw / norm
        vec = local - (x[2] * u0 + x[3] * v0)
        along = vec @ axis
        radial = vec - np.outer(along, axis)
        e = radial / np.maximum(np.linalg.norm(radial, axis=1), 1e-12)[:, None]
        eu, ev = e @ u0, e @ v0
        out = np.empty((len(local), 5))
        out[:, 0] = -along * eu / norm
        out[:, 1] = -along * ev / norm
        out[:, 2] = -eu
        out[:, 3] = -ev
        out[:, 4] = -1.0
        return out

    # Robust (soft L1) loss scaled to the residuals' own spread: clutter at a pipe's mouth or
    # a patch of an adjacent surface must not inflate the radius.
    scale = max(1.4826 * float(np.median(np.abs(fun(x0)))), 1e-4)
    sol = least_squares(
        fun, x0, jac=jac, method="trf", loss="soft_l1", f_scale=scale, max_nfev=100
    )
    return _solution(sol.x, a0, u0, v0, centre, params)


def refine_along_rays(
    points: np.ndarray,
    origins: np.ndarray,
    sigma_m: np.ndarray,
    params: dict,
    *,
    max_points: int = 1500,
) -> dict:
    """Maximum-likelihood refit of a cylinder under depth noise along the sensor rays.

    A depth camera measures each point's range along a known ray; the error is in that range
    (σ growing with depth), not in the point's distance to the surface. Near the silhouette of
    a thin cylinder the ray grazes the surface, so range noise smears points tangentially and a
    geometric fit reads the smear as curvature: on 2 cm rails seen at 1-2 m the geometric fit
    returns radii 25-30 % small. Here each residual is the measured range minus the range at
    which the point's ray meets the cylinder, over ``sigma_m``; a ray that misses the cylinder
    adds its miss distance instead, so the residuals stay continuous at the silhouette.

    Parameters
    ----------
    points : (N, 3) array
        The cylinder's points, m.
    origins : (N, 3) array
        The sensor position each point was measured from, m.
    sigma_m : (N,) array
        Range noise σ of each point, m.
    params : dict
        Starting cylinder (``axis``, ``point``, ``radius``), e.g. from `refine`.
    """
    if len(points) > max_points:
        idx = np.random.default_rng(0).choice(len(points), max_points, replace=False)
        points, origins, sigma_m = points[idx], origins[idx], sigma_m[idx]
    a0 = np.asarray(params["axis"], dtype=np.float64)
    centre = params["point"] + ((points - params["point"]) @ a0).mean() * a0
    u0, v0 = _orthonormal(a0)
    ray = points - origins
    measured = np.linalg.norm(ray, axis=1)
    ray /= np.maximum(measured, 1e-12)[:, None]
    rel = origins - centre
    inv_sigma = 1.0 / np.maximum(sigma_m, 1e-4)
    x0 = np.array([0.0, 0.0, 0.0, 0.0, params["radius"]])

    def fun(x: np.ndarray) -> np.ndarray:
        axis = a0 + x[0] * u0 + x[1] * v0
        axis = axis / np.sqrt(axis @ axis)
        w = rel - (x[2] * u0 + x[3] * v0)  # sensor relative to the axis point
        dp = ray - np.outer(ray @ axis, axis)  # components across the axis
        wp = w - np.outer(w @ axis, axis)
        a = np.maximum(np.einsum("ij,ij->i", dp, dp), 1e-12)
        b = np.einsum("ij,ij->i", dp, wp)
        t_close = -b / a  # range of the ray's closest approach to the axis
        miss2 = np.einsum("ij,ij->i", wp, wp) - b * b / a  # squared closest distance
        disc = x[4] ** 2 - miss2
        hit = disc >= 0.0
        half = np.sqrt(np.maximum(disc, 0.0) / a)
        t_hit = t_close - half  # the first crossing in front of the sensor: the near wall of
        t_hit = np.where(t_hit > 0.0, t_hit, t_close + half)  # a pipe, the far one of a tunnel
        along = np.where(hit, measured - t_hit, measured - t_close) * inv_sigma
        off = np.where(hit, 0.0, np.sqrt(np.maximum(miss2, 0.0)) - x[4]) * 3.0 * inv_sigma
        return np.concatenate([along, off])

    sol = least_squares(fun, x0, method="trf", loss="cauchy", f_scale=2.0, max_nfev=100)
    # a second solve without the points the first leaves beyond 3 σ (a post's top, a patch of
    # the surface behind): the Cauchy loss bounds their pull but does not remove it
    res = np.abs(sol.fun).reshape(2, -1).max(axis=0)
    keep = res <= 3.0
    if 20 <= keep.sum() < len(keep):
        ray, measured, rel, inv_sigma = ray[keep], measured[keep], rel[keep], inv_sigma[keep]
        sol = least_squares(fun, sol.x, method="trf", loss="cauchy", f_scale=2.0, max_nfev=100)
    return _solution(sol.x, a0, u0, v0, centre, params)
