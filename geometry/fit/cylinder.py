"""Cylinder model for RANSAC: hypotheses from 2 oriented points, residuals, geometric refit.

Parameters are ``(axis (3,) unit, point (3,) on the axis, radius)``. The axis of a hypothesis is
the cross product of the two sample normals and the axis point the intersection of the normal
lines projected onto the plane orthogonal to it (Schnabel, Wahl & Klein, "Efficient RANSAC for
Point-Cloud Shape Detection", CGF 2007).
"""

from __future__ import annotations

import numpy as np

from .._compiled import kernel
from .._types import row_dot as _row_dot
from . import _lsq

_kernels = kernel("fit._lsq_kernels")

N_SAMPLES = 2
NAME = "cylinder"


def orthonormal(axis: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing the unit vector(s) ``axis`` (..., 3) to a right-handed basis."""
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
    u, v = orthonormal(axis)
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
    return {"axis": axis, "axis_point": point, "radius": radius}, ok


def _along_rho(params: dict, points: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """(K, M) offsets along the axes, v·a with v = p − c, and distances from the axes."""
    axis, point = params["axis"], params["axis_point"]
    # In-place on the (K, M) temporaries, and per-point dot products by columns (a reduction
    # along a length-3 axis is several times slower): same operations, same order, same bits.
    along = axis @ points.T  # (K, M) p·a
    along -= np.einsum("kj,kj->k", point, axis)[:, None]  # v·a = p·a − c·a
    sq = point @ points.T
    sq *= -2.0
    sq += _row_dot(points, points)[None, :]
    sq += (point * point).sum(axis=1)[:, None]  # |v|²
    sq -= along * along
    return along, np.sqrt(np.maximum(sq, 0.0, out=sq), out=sq)


def distance(params: dict, points: np.ndarray) -> np.ndarray:
    """Distances (K, M) to the cylinder surfaces (the first output of `residuals`)."""
    _, rho = _along_rho(params, points)
    return np.abs(np.subtract(rho, params["radius"][:, None], out=rho), out=rho)


def residuals(
    params: dict, points: np.ndarray, normals: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distances (K, M) to the cylinder surfaces and |cos| of normal vs radial direction.

    Expanded into matrix products (|v|² − (v·a)² with v = p − c, and the radial·normal term
    likewise), so K hypotheses over M points cost a few BLAS calls and no (K, M, 3) array.
    The numpy definition of what `afford.geometry.fit._ransac_kernels` scores (its tests
    compare the two).
    """
    axis, point = params["axis"], params["axis_point"]
    along, rho = _along_rho(params, points)
    dist = np.abs(rho - params["radius"][:, None])
    vn = np.subtract(_row_dot(normals, points)[None, :], point @ normals.T)  # v·n
    an = axis @ normals.T  # a·n
    an *= along
    vn -= an
    cos = np.abs(vn, out=vn)
    cos /= np.maximum(rho, 1e-12, out=an)
    return dist, cos


def _solution(x, a0, u0, v0, centre, params: dict) -> dict:
    """The cylinder of a refit's solution vector (axis tilt along u0, v0; axis point shift
    in their plane; radius), or the starting ``params`` if it is degenerate."""
    axis = a0 + x[0] * u0 + x[1] * v0
    axis /= np.linalg.norm(axis)
    radius = float(x[4])
    if not np.isfinite(radius) or radius <= 0 or not np.isfinite(axis).all():
        return params
    return {"axis": axis, "axis_point": centre + x[2] * u0 + x[3] * v0, "radius": radius}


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
    centre = params["axis_point"] + ((points - params["axis_point"]) @ a0).mean() * a0
    u0, v0 = orthonormal(a0)
    local = points - centre
    x0 = np.array([0.0, 0.0, 0.0, 0.0, params["radius"]])  # start at the hypothesis

    # jac(x) follows fun(x) at the same x (`_lsq.solve` takes the Jacobian where it has just
    # accepted a step): fun keeps what both compute, the same operations on the same values.
    last: dict = {}

    def common(x: np.ndarray) -> tuple[float, np.ndarray, np.ndarray, np.ndarray]:
        key = x.tobytes()
        if last.get("key") != key:
            raw = a0 + x[0] * u0 + x[1] * v0
            norm = np.sqrt(raw @ raw)
            axis = raw / norm
            vec = local - (x[2] * u0 + x[3] * v0)
            last.update(key=key, shared=(norm, axis, vec, vec @ axis))
        return last["shared"]

    def fun(x: np.ndarray) -> np.ndarray:
        # sqrt(max(|vec|² − along², 0)) − r, the element-wise part in one compiled loop
        _, _, vec, along = common(x)
        out = np.empty(len(along))
        _kernels.cylinder_residuals(np.einsum("ij,ij->i", vec, vec), along, float(x[4]), out)
        return out

    def jac(x: np.ndarray) -> np.ndarray:
        # rho = |vec - (vec.a) a|: d rho / d a = -(vec.a) e (e the unit radial direction, which
        # is orthogonal to a), d a / d x0 = (I - a a^T) u0 / |a_raw|; d rho / d shift = -e.
        norm, axis, vec, along = common(x)
        e = np.empty_like(vec)
        _kernels.cylinder_radial_units(vec, along, axis, e)
        out = np.empty((len(local), 5))
        _kernels.cylinder_jacobian(along, e @ u0, e @ v0, float(norm), out)
        return out

    # Robust (soft L1) loss scaled to the residuals' own spread: clutter at a pipe's mouth or
    # a patch of an adjacent surface must not inflate the radius.
    scale = max(1.4826 * float(np.median(np.abs(fun(x0)))), 1e-4)
    sol = _lsq.solve(fun, jac, x0, loss="soft_l1", f_scale=scale, max_nfev=100)
    return _solution(sol.x, a0, u0, v0, centre, params)


def _ray_crossing(ray, w, axis, radius):
    """Where unit rays ``ray`` (N, 3) from sensors at ``w`` (relative to a point on the unit
    ``axis``) pass a cylinder of ``radius``: the squared distance of closest approach to the
    axis (N,), the range of that approach, the range of the first crossing in front of the
    sensor (the near wall of a pipe, the far one of a tunnel) and whether the ray hits."""
    dp = ray - np.outer(ray @ axis, axis)  # components across the axis
    wp = w - np.outer(w @ axis, axis)
    a = np.maximum(np.einsum("ij,ij->i", dp, dp), 1e-12)
    b = np.einsum("ij,ij->i", dp, wp)
    t_close = -b / a
    miss2 = np.einsum("ij,ij->i", wp, wp) - b * b / a
    disc = radius * radius - miss2
    half = np.sqrt(np.maximum(disc, 0.0) / a)
    t_hit = t_close - half
    t_hit = np.where(t_hit > 0.0, t_hit, t_close + half)
    return miss2, t_close, t_hit, disc >= 0.0


def _ray_residuals(ray, measured, rel, inv_sigma, a0, u0, v0):
    """The residual function of `refine_along_rays` for unit rays ``ray`` from sensors at
    ``rel`` (relative to the reference axis point) with measured ranges ``measured``."""

    def fun(x: np.ndarray) -> np.ndarray:
        axis = a0 + x[0] * u0 + x[1] * v0
        axis = axis / np.sqrt(axis @ axis)
        w = rel - (x[2] * u0 + x[3] * v0)  # sensor relative to the axis point
        miss2, t_close, t_hit, hit = _ray_crossing(ray, w, axis, x[4])
        along = np.where(hit, measured - t_hit, measured - t_close) * inv_sigma
        off = np.where(hit, 0.0, np.sqrt(np.maximum(miss2, 0.0)) - x[4]) * 3.0 * inv_sigma
        return np.concatenate([along, off])

    return fun


def _ray_jacobian(ray, measured, rel, inv_sigma, a0, u0, v0):
    """Analytic Jacobian of `_ray_residuals` (same arguments), (2N, 5).

    With a the unit axis, w the sensor relative to the axis point and r the unit ray:
    A = 1 - (r.a)^2, B = r.w - (r.a)(w.a), C = |w|^2 - (w.a)^2; the closest approach is at
    range -B/A, the squared miss distance is C - B^2/A and the hit lies half =
    sqrt((R^2 - miss^2)/A) before (or after) it. a depends on x0, x1 through
    da = (I - a a^T) u0 / |a_raw|; w on x2, x3 through dw = -u0, -v0.
    """
    n = len(ray)

    def jac(x: np.ndarray) -> np.ndarray:
        raw = a0 + x[0] * u0 + x[1] * v0
        norm = np.sqrt(raw @ raw)
        axis = raw / norm
        g = [(u0 - (axis @ u0) * axis) / norm, (v0 - (axis @ v0) * axis) / norm]
        radius = x[4]
        w = rel - (x[2] * u0 + x[3] * v0)
        ra, wa = ray @ axis, w @ axis
        a = np.maximum(1.0 - ra * ra, 1e-12)
        b = np.einsum("ij,ij->i", ray, w) - ra * wa
        c = np.einsum("ij,ij->i", w, w) - wa * wa
        t_close = -b / a
        miss2 = np.maximum(c - b * b / a, 0.0)
        disc = radius * radius - miss2
        hit = disc >= 0.0
        half = np.sqrt(np.maximum(disc, 0.0) / a)
        far = hit & (t_close - half <= 0.0)  # the far wall: the sensor is inside
        sign = np.where(far, 1.0, -1.0)  # t = t_close + sign * half on a hit
        half_safe = np.maximum(half, 1e-9)
        miss = np.maximum(np.sqrt(miss2), 1e-12)
        dp = ray - ra[:, None] * axis
        wp = w - wa[:, None] * axis
        out = np.zeros((2 * n, 5))
        for k in range(4):
            if k < 2:  # axis tilt
                rg, wg = ray @ g[k], w @ g[k]
                da = -2.0 * ra * rg
                db = -(wa * rg + ra * wg)
                dc = -2.0 * wa * wg
            else:  # axis point shift: dw = -u0 or -v0
                e = u0 if k == 2 else v0
                da = np.zeros(n)
                db = -(dp @ e)
                dc = -2.0 * (wp @ e)
            dt_close = -db / a + b * da / (a * a)
            dm2 = dc - 2.0 * b * db / a + b * b * da / (a * a)
            dhalf = (-dm2 / a - disc * da / (a * a)) / (2.0 * half_safe)
            dt = np.where(hit, dt_close + sign * dhalf, dt_close)
            out[:n, k] = -dt * inv_sigma
            out[n:, k] = np.where(hit, 0.0, dm2 / (2.0 * miss)) * 3.0 * inv_sigma
        dt_r = np.where(hit, sign * radius / (a * half_safe), 0.0)
        out[:n, 4] = -dt_r * inv_sigma
        out[n:, 4] = np.where(hit, 0.0, -3.0 * inv_sigma)
        return out

    return jac


def _ray_setup(points, origins, sigma_m, params, max_points):
    if len(points) > max_points:
        idx = np.random.default_rng(0).choice(len(points), max_points, replace=False)
        points, origins, sigma_m = points[idx], origins[idx], sigma_m[idx]
    a0 = np.asarray(params["axis"], dtype=np.float64)
    centre = params["axis_point"] + ((points - params["axis_point"]) @ a0).mean() * a0
    u0, v0 = orthonormal(a0)
    ray = points - origins
    measured = np.linalg.norm(ray, axis=1)
    ray /= np.maximum(measured, 1e-12)[:, None]
    rel = origins - centre
    inv_sigma = 1.0 / np.maximum(sigma_m, 1e-4)
    return ray, measured, rel, inv_sigma, a0, u0, v0, centre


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
        Starting cylinder (``axis``, ``axis_point``, ``radius``), e.g. from `refine`.
    """
    ray, measured, rel, inv_sigma, a0, u0, v0, centre = _ray_setup(
        points, origins, sigma_m, params, max_points
    )
    x0 = np.array([0.0, 0.0, 0.0, 0.0, params["radius"]])
    args = (ray, measured, rel, inv_sigma, a0, u0, v0)
    kw = {"loss": "cauchy", "f_scale": 2.0, "max_nfev": 100}
    sol = _lsq.solve(_ray_residuals(*args), _ray_jacobian(*args), x0, **kw)
    # a second solve without the points the first leaves beyond 3 σ (a post's top, a patch of
    # the surface behind): the Cauchy loss bounds their pull but does not remove it
    res = np.abs(sol.fun).reshape(2, -1).max(axis=0)
    keep = res <= 3.0
    if 20 <= keep.sum() < len(keep):
        args = (ray[keep], measured[keep], rel[keep], inv_sigma[keep], a0, u0, v0)
        sol = _lsq.solve(_ray_residuals(*args), _ray_jacobian(*args), sol.x, **kw)
    return _solution(sol.x, a0, u0, v0, centre, params)


def _ray_solve(
    points, origins, sigma_m, params, *, max_points: int, max_nfev: int, tol: float
) -> dict:
    """One Cauchy-loss solve of the `refine_along_rays` problem (no trimming)."""
    ray, measured, rel, inv_sigma, a0, u0, v0, centre = _ray_setup(
        points, origins, sigma_m, params, max_points
    )
    x0 = np.array([0.0, 0.0, 0.0, 0.0, params["radius"]])
    args = (ray, measured, rel, inv_sigma, a0, u0, v0)
    sol = _lsq.solve(
        _ray_residuals(*args),
        _ray_jacobian(*args),
        x0,
        loss="cauchy",
        f_scale=2.0,
        max_nfev=max_nfev,
        ftol=tol,
        xtol=tol,
    )
    return _solution(sol.x, a0, u0, v0, centre, params)


def ray_offsets(
    points: np.ndarray, origins: np.ndarray, params: dict
) -> tuple[np.ndarray, np.ndarray]:
    """Where each point's sensor ray passes the cylinder.

    Parameters
    ----------
    points, origins : (N, 3) arrays
        Points and the sensor position each was measured from, m.
    params : dict
        The cylinder (``axis``, ``axis_point``, ``radius``).

    Returns
    -------
    miss_m : (N,) array
        Closest distance between the ray and the axis, m. It depends on the pixel, not on the
        measured range, so it carries no range noise: a ray with ``miss_m > radius`` cannot
        have seen the cylinder.
    range_residual_m : (N,) array
        Measured range minus the range at which the ray first meets the cylinder (the far
        wall when the sensor is inside), or minus the range of its closest approach to the
        axis when it misses, m.
    """
    axis, radius = np.asarray(params["axis"], dtype=np.float64), float(params["radius"])
    ray = points - origins
    measured = np.linalg.norm(ray, axis=1)
    ray = ray / np.maximum(measured, 1e-12)[:, None]
    miss2, t_close, t_hit, hit = _ray_crossing(ray, origins - params["axis_point"], axis, radius)
    return np.sqrt(np.maximum(miss2, 0.0)), measured - np.where(hit, t_hit, t_close)


def refine_thin_along_rays(
    points: np.ndarray,
    origins: np.ndarray,
    sigma_m: np.ndarray,
    params: dict,
    *,
    members: np.ndarray,
    end_trim_m: float = 0.03,
    max_miss: float = 2.0,
    window_sigmas: float = 4.0,
    rounds: int = 2,
    silhouette_quantile: float = 0.995,
    max_points: int = 1500,
) -> tuple[dict, np.ndarray]:
    """Ray refit of a thin cylinder on a support chosen by ray geometry, not by the old fit.

    Near the silhouette of a cylinder whose radius is about the range noise (a 2 cm post at
    2-3 m, a 1 cm handle), which points an inlier test keeps depends on the noise: a fit whose
    radius came out 40 % small keeps the silhouette points that noise pulled onto it and drops
    the others, and a ray fit on that biased sample reads radii 20-30 % large. So each round
    (1) gathers, from the candidate ``points``, those whose ray passes within ``max_miss``
    radii of the axis (a noise-free test) and whose range lies within ``window_sigmas`` σ plus
    one radius of the surface, between the ends of the ``members``' axial extent less
    ``end_trim_m`` (or two radii) at each end, where the cylinder meets the floor, a rail or a
    seat; (2) solves the ray problem of `refine_along_rays` on them; (3) drops the points
    whose ray misses the new cylinder (a mixed pixel at the silhouette lies on a ray that
    grazes past it, between the cylinder and the background behind: it can only widen the
    fit) or whose range is beyond 3 σ, and solves again.

    Parameters
    ----------
    points, origins : (N, 3) arrays
        Candidate points (the fit's own and unlabelled ones nearby) and their sensors, m.
    sigma_m : (N,) array
        Range noise σ of each point, m.
    params : dict
        Starting cylinder (``axis``, ``axis_point``, ``radius``), e.g. from `refine`.
    members : (N,) bool array
        The points the fit labels; their axial extent bounds the support.
    end_trim_m : float
        Least length left out at each end of that extent, m.
    max_miss, window_sigmas : float
        Support test: ray-to-axis distance in radii, range offset in σ (plus one radius).
    rounds : int
        Gather-and-solve rounds.
    silhouette_quantile : float, in (0, 1]
        The radius is capped at this quantile of the rays' miss distances (points within
        2 σ in range; the silhouette bound, less the few mixed pixels beyond it) plus the
        widest step between those distances in its upper half (the sampling's resolution).

    Returns
    -------
    params : dict
        The refitted cylinder.
    support : (N,) bool array
        The points of the last solve.
    """
    members = np.asarray(members, dtype=bool)
    if members.shape != (len(points),) or not members.any():
        raise ValueError(
            f"members: expected a ({len(points)},) bool mask with at least one member, "
            f"got shape {members.shape} with {int(members.sum())}"
        )

    def solve(idx: np.ndarray, start: dict) -> dict:
        return _ray_solve(
            points[idx], origins[idx], sigma_m[idx], start,
            max_points=max_points, max_nfev=100, tol=1e-6,
        )  # fmt: skip

    cur = params
    trim = max(end_trim_m, 2.0 * float(params["radius"]))
    support = np.zeros(len(points), dtype=bool)
    for _ in range(rounds):
        along = (points[members] - cur["axis_point"]) @ cur["axis"]
        lo, hi = np.quantile(along, [0.01, 0.99]) + np.array([trim, -trim])
        radius = float(cur["radius"])
        miss, res = ray_offsets(points, origins, cur)
        along = (points - cur["axis_point"]) @ cur["axis"]
        sel = (miss <= max_miss * radius) & (np.abs(res) <= window_sigmas * sigma_m + radius)
        sel &= (along >= lo) & (along <= hi)
        if sel.sum() < 20:
            break
        idx = np.flatnonzero(sel)
        cur = solve(idx, cur)
        miss, res = ray_offsets(points[idx], origins[idx], cur)
        keep = (miss <= cur["radius"]) & (np.abs(res) <= 3.0 * sigma_m[idx])
        if keep.sum() >= 20:
            idx = idx[keep]
            cur = solve(idx, cur)
        support[:] = False
        support[idx] = True
    if not support.any():
        return cur, support
    # The silhouette caps the radius: a ray that met the cylinder passes within one radius of
    # its axis, and that distance carries no range noise, so the radius is at most the
    # largest miss distance among the points in range (less the mixed pixels, a few per
    # cent, on rays grazing past the silhouette), plus the widest step between the miss
    # distances sampled below it: a pixel grid whose columns run along the axis samples
    # them a pixel apart, and the silhouette lies anywhere in the step beyond the last one.
    # Where σ approaches the radius (a 2 cm post at 3 m) the range profile alone hardly
    # constrains it.
    miss, res = ray_offsets(points, origins, cur)
    along = (points - cur["axis_point"]) @ cur["axis"]
    span = along[support]
    near = (miss <= max_miss * cur["radius"]) & (np.abs(res) <= 2.0 * sigma_m)
    near &= (along >= span.min()) & (along <= span.max())
    if near.sum() >= 20:
        d = miss[near]
        top = float(np.quantile(d, silhouette_quantile))
        levels = np.unique(np.round(d[(d <= top) & (d >= 0.5 * top)], 6))  # micrometres
        step = float(np.diff(levels).max()) if len(levels) > 1 else top
        if top + step < cur["radius"]:
            cur = {**cur, "radius": top + step}
    return cur, support
