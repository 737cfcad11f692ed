"""Plane model for RANSAC: hypotheses from 3 oriented points, residuals, least-squares refit.

Parameters are ``(normal (3,), offset)`` with ``normal · x + offset = 0``. Batched functions take
K hypotheses at once, as trimesh's ``plane_fit`` does for p planes.
"""

from __future__ import annotations

import numpy as np

N_SAMPLES = 3
NAME = "plane"


def from_samples(
    p: np.ndarray,
    n: np.ndarray,
    cos_tol: float,
    radius_range: tuple[float, float] | None = None,
) -> tuple[dict, np.ndarray]:
    """K plane hypotheses from (K, 3, 3) sample points; rejected where sample normals disagree."""
    normal = np.cross(p[:, 1] - p[:, 0], p[:, 2] - p[:, 0])
    length = np.linalg.norm(normal, axis=1)
    ok = length > 1e-12
    normal = normal / np.where(ok, length, 1.0)[:, None]
    agree = np.abs(np.einsum("ksj,kj->ks", n, normal)) >= cos_tol
    ok &= agree.all(axis=1)
    offset = -np.einsum("kj,kj->k", normal, p[:, 0])
    return {"normal": normal, "offset": offset}, ok


def distance(params: dict, points: np.ndarray) -> np.ndarray:
    """Distances (K, M) to the planes (the first output of `residuals`)."""
    dist = points @ params["normal"].T
    dist += params["offset"]
    return np.abs(dist, out=dist).T  # in place: no (M, K) temporaries


def residuals(
    params: dict, points: np.ndarray, normals: np.ndarray
) -> tuple[np.ndarray, np.ndarray]:
    """Distances (K, M) and |cos| between point normals and the model normal (K, M)."""
    cos = normals @ params["normal"].T
    return distance(params, points), np.abs(cos, out=cos).T


def refine(points: np.ndarray, normals: np.ndarray, params: dict) -> dict:
    """Total-least-squares plane through ``points`` (one hypothesis, unbatched)."""
    centre = points.mean(axis=0)
    _, _, vt = np.linalg.svd(points - centre, full_matrices=False)
    normal = vt[2] if vt[2] @ params["normal"] >= 0 else -vt[2]
    return {"normal": normal, "offset": float(-normal @ centre)}


def refine_robust(points: np.ndarray, params: dict, *, iterations: int = 5) -> dict:
    """Plane through ``points`` by iteratively reweighted total least squares.

    Tukey biweights at 2.5 times the residuals' robust scale (1.4826 MAD): points of a
    neighbouring surface (a far stair tread's fit holds riser points within its threshold) or
    flying pixels at the plane's rim get no weight at all, where a plain TLS fit tilts towards
    them (a tread 3.2° off, 1.6° here).
    """
    q = points[:: max(1, len(points) // 20000)]  # 20 000 points fix a normal to ~0.01°
    fit = refine(q, q, params)
    normal, centre = fit["normal"], q.mean(axis=0)
    for _ in range(iterations):
        r = (q - centre) @ normal
        scale = 1.4826 * np.median(np.abs(r)) + 1e-9
        u = r / (2.5 * scale)
        w = np.where(np.abs(u) < 1.0, (1.0 - u * u) ** 2, 0.0)
        centre = (w[:, None] * q).sum(axis=0) / w.sum()
        _, _, vt = np.linalg.svd((q - centre) * np.sqrt(w)[:, None], full_matrices=False)
        normal = vt[2] if vt[2] @ params["normal"] >= 0 else -vt[2]
    return {"normal": normal, "offset": float(-normal @ centre)}
