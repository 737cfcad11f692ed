"""Sphere model for RANSAC: hypotheses from 2 oriented points, residuals, geometric refit.

Parameters are ``(center (3,), radius)``. A hypothesis centre is the midpoint of the shortest
segment between the two normal lines (Schnabel, Wahl & Klein 2007).
"""

from __future__ import annotations

import numpy as np

from .._compiled import kernel
from .._types import row_dot as _row_dot
from . import _lsq

_kernels = kernel("fit._lsq_kernels")

N_SAMPLES = 2
NAME = "sphere"


def from_samples(
    p: np.ndarray, n: np.ndarray, cos_tol: float, radius_range: tuple[float, float]
) -> tuple[dict, np.ndarray]:
    """K sphere hypotheses from (K, 2, 3) oriented samples; implausible ones flagged False."""
    d0, d1 = n[:, 0], n[:, 1]
    w = p[:, 0] - p[:, 1]
    b = np.einsum("kj,kj->k", d0, d1)
    d = np.einsum("kj,kj->k", d0, w)
    e = np.einsum("kj,kj->k", d1, w)
    denom = 1.0 - b**2
    ok = denom > 1e-3
    denom = np.where(ok, denom, 1.0)
    s = (b * e - d) / denom
    t = (e - b * d) / denom
    c0 = p[:, 0] + s[:, None] * d0
    c1 = p[:, 1] + t[:, None] * d1
    centre = 0.5 * (c0 + c1)
    r0 = np.linalg.norm(p[:, 0] - centre, axis=1)
    r1 = np.linalg.norm(p[:, 1] - centre, axis=1)
    radius = 0.5 * (r0 + r1)
    ok &= np.linalg.norm(c0 - c1, axis=1) <= 0.1 * radius + 1e-3
    ok &= np.abs(r0 - r1) <= 0.1 * radius + 1e-3
    ok &= (radius >= radius_range[0]) & (radius <= radius_range[1])
    del cos_tol  # a sphere's sample normals are checked by the centre consistency above
    return {"center": centre, "radius": radius}, ok


def _rho(centre: np.ndarray, points: np.ndarray) -> np.ndarray:
    """(K, M) distances of the points from the centres."""
    # in place on the (K, M) temporaries, per-point dot products by columns: same bits
    sq = centre @ points.T
    sq *= -2.0
    sq += _row_dot(points, points)[None, :]
    sq += (centre * centre).sum(axis=1)[:, None]
    return np.sqrt(np.maximum(sq, 0.0, out=sq), out=sq)


def distance(params: dict, points: np.ndarray) -> np.ndarray:
    """Distances (K, M) to the spheres (the first output of `residuals`)."""
    rho = _rho(params["center"], points)
    return np.abs(np.subtract(rho, params["radius"][:, None], out=rho), out=rho)


def residuals(
    params: dict, points: np.ndarray, normals: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distances (K, M) to the spheres and |cos| of normal vs radial direction (as matrix
    products: |p − c|² = |p|² − 2 p·c + |c|², (p − c)·n = p·n − c·n). The numpy definition of
    what `afford.geometry.fit._ransac_kernels` scores (its tests compare the two)."""
    centre = params["center"]
    rho = _rho(centre, points)
    dist = np.abs(rho - params["radius"][:, None])
    vn = np.subtract(_row_dot(normals, points)[None, :], centre @ normals.T)
    cos = np.abs(vn, out=vn)
    cos /= np.maximum(rho, 1e-12, out=rho)
    return dist, cos


def refine(
    points: np.ndarray, normals: np.ndarray, params: dict, *, max_points: int = 1500
) -> dict:
    """Geometric least-squares refit of centre and radius (unbatched)."""
    if len(points) > max_points:
        idx = np.random.default_rng(0).choice(len(points), max_points, replace=False)
        points = points[idx]
    x0 = np.r_[params["center"], params["radius"]]

    # jac(x) follows fun(x) at the same x (`_lsq.solve`): fun keeps the offsets and their
    # lengths (np.linalg.norm(vec, axis=1), as numpy computes it) for it, each one compiled loop
    pts = np.ascontiguousarray(points, dtype=np.float64)
    last: dict = {}

    def common(x: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        key = x.tobytes()
        if last.get("key") != key:
            vec, length = np.empty_like(pts), np.empty(len(pts))
            _kernels.row_lengths(pts, np.ascontiguousarray(x[:3]), vec, length)
            last.update(key=key, shared=(vec, length))
        return last["shared"]

    def fun(x: np.ndarray) -> np.ndarray:
        return common(x)[1] - x[3]

    def jac(x: np.ndarray) -> np.ndarray:
        vec, length = common(x)
        out = np.empty((len(pts), 4))
        _kernels.sphere_jacobian(vec, length, out)  # -vec / max(length, 1e-12), then -1
        return out

    sol = _lsq.solve(fun, jac, x0, max_nfev=200)
    if not np.isfinite(sol.x).all() or sol.x[3] <= 0:
        return params
    return {"center": sol.x[:3], "radius": float(sol.x[3])}
