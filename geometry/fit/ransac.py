"""Batched, locally sampled RANSAC for one shape over oriented points.

Hypotheses are drawn from a seed point and its nearest neighbours (localised sampling, as in
Schnabel et al. 2007: a minimal sample on one surface is far likelier from one neighbourhood),
scored in batches on a random subset, and the best few re-scored on all points. An inlier lies
within its own distance threshold ``eps`` of the surface *and* has a normal within the angle
tolerance (cosine ``cos_min``), both per point so they can grow with depth.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._compiled import kernel
from . import cylinder, plane, sphere
from .model import ShapeModel

_kernels = kernel("fit._ransac_kernels")

#: The fit module of each shape name.
SHAPES: dict[str, ShapeModel] = {"plane": plane, "cylinder": cylinder, "sphere": sphere}


@dataclass(frozen=True, slots=True)
class ShapeFit:
    """The best model of one shape: parameters, boolean inlier mask, MSAC score, inlier count."""

    shape: str
    params: dict
    inliers: np.ndarray
    score: float
    count: int


def one(batch: dict, k: int) -> dict:
    """Hypothesis ``k`` of a batch (arrays with a leading K axis) as a single hypothesis:
    vectors stay arrays, scalars become floats."""
    return {key: value[k] if value.ndim > 1 else float(value[k]) for key, value in batch.items()}


def batch_of(params: dict) -> dict:
    """A single hypothesis as a batch of one (the inverse of :func:`one`)."""
    return {key: np.asarray(value, dtype=np.float64)[None, ...] for key, value in params.items()}


def distance(shape: str, params: dict, points: np.ndarray) -> np.ndarray:
    """(M,) point-to-surface distances of one hypothesis, m."""
    return SHAPES[shape].distance(batch_of(params), points)[0]


def inlier_mask(shape: str, params: dict, points, normals, eps, cos_min) -> np.ndarray:
    """Boolean (M,) inliers of a single hypothesis."""
    return score_single(shape, params, points, normals, eps, cos_min)[0]


def msac(dist: np.ndarray, cos: np.ndarray, eps: np.ndarray, cos_min: np.ndarray):
    """Inlier masks and MSAC scores: each inlier adds 1 − (d/ε)², so tighter fits score higher.

    Counting inliers alone cannot tell a plane through the top of a pipe from the pipe once the
    thresholds are as loose as far-range depth noise needs; the truncated quadratic cost
    (Torr & Zisserman, "MLESAC", CVIU 2000) can. The numpy definition of what the compiled
    `scores_by_block` computes (its tests compare the two).
    """
    inl = dist <= eps
    inl &= cos >= cos_min
    gain = np.divide(dist, eps)  # then 1 − gain² in place, 0 outside
    gain *= gain
    np.subtract(1.0, gain, out=gain)
    np.copyto(gain, 0.0, where=~inl)
    return inl, gain.sum(axis=-1)


def _fused_scores(mod: ShapeModel, params: dict, points, normals, eps, cos_min, scores, inliers):
    """The compiled loop of ``mod`` (`_ransac_kernels`) on contiguous float64 arrays."""
    f8 = np.ascontiguousarray
    if mod is plane:
        args = (f8(params["normal"], dtype=np.float64), f8(params["offset"], dtype=np.float64))
        run = _kernels.plane_scores
    elif mod is cylinder:
        args = tuple(f8(params[key], dtype=np.float64) for key in ("axis", "axis_point", "radius"))
        run = _kernels.cylinder_scores
    else:
        args = (f8(params["center"], dtype=np.float64), f8(params["radius"], dtype=np.float64))
        run = _kernels.sphere_scores
    run(*args, f8(points, dtype=np.float64), f8(normals, dtype=np.float64), eps, cos_min,
        scores, inliers)  # fmt: skip


def scores_by_block(mod: ShapeModel, params: dict, points, normals, eps, cos_min,
                    *, masks: bool = False):  # fmt: skip
    """MSAC scores (K,) of a batch of hypotheses (and their (K, M) inlier masks if ``masks``):
    `msac` of the shape's `residuals`, computed by the compiled fused loop
    (`afford.geometry.fit._ransac_kernels`: no (K, M) temporaries; the same inliers, scores
    equal to rounding)."""
    k, m = len(next(iter(params.values()))), len(points)
    eps = np.ascontiguousarray(np.broadcast_to(eps, (m,)), dtype=np.float64)
    cos_min = np.ascontiguousarray(np.broadcast_to(cos_min, (m,)), dtype=np.float64)
    scores = np.zeros(k)
    inliers = np.zeros((k, m), dtype=bool) if masks else None
    if m:
        _fused_scores(mod, params, points, normals, eps, cos_min, scores,
                      None if inliers is None else inliers.view(np.uint8))  # fmt: skip
    return inliers, scores


def score_single(shape: str, params: dict, points, normals, eps, cos_min):
    """Inlier mask (M,) and MSAC score of one hypothesis."""
    inl, score = scores_by_block(
        SHAPES[shape], batch_of(params), points, normals, eps, cos_min, masks=True
    )
    return inl[0], float(score[0])


def _sample(mod: ShapeModel, pts, nrm, tree, sub, knn, k, rng, cos_tol, radius_range):
    # sub None: every point (the draws index the points themselves, as they would np.arange)
    n_sub = len(pts) if sub is None else len(sub)
    seeds = rng.integers(n_sub, size=k)
    seeds = seeds if sub is None else sub[seeds]
    kk = min(knn, len(pts))
    _, neighbours = tree.query(pts[seeds], k=kk)
    neighbours = neighbours.reshape(k, kk)
    picks = rng.integers(1, kk, size=(k, mod.N_SAMPLES - 1)) if kk > 1 else np.zeros((k, 1), int)
    others = np.take_along_axis(neighbours, picks, axis=1)
    if mod is not plane:
        # A quarter of the pairs take their partner anywhere in the subset: two normals cm apart
        # on a 2 m tunnel wall are parallel within the noise, so large radii need far pairs.
        far = rng.random(k) < 0.25
        partners = rng.integers(n_sub, size=int(far.sum()))
        others[far, 0] = partners if sub is None else sub[partners]
    idx = np.concatenate([seeds[:, None], others], axis=1)
    return mod.from_samples(pts[idx], nrm[idx], cos_tol, radius_range)


def best_fit(
    shape: str,
    points: np.ndarray,
    normals: np.ndarray,
    eps: np.ndarray,
    cos_min: np.ndarray,
    *,
    sub: np.ndarray | None,
    tree,
    knn: int,
    rng: np.random.Generator,
    radius_range: tuple[float, float],
    batch: int = 64,
    max_batches: int = 6,
    confidence: float = 0.99,
    refine_rounds: int = 2,
) -> ShapeFit | None:
    """Best model of ``shape`` on ``points`` (M, 3), or None if no hypothesis is plausible.

    ``sub`` indexes the scoring subset (seeds are drawn from it; None: all points, the same
    draws and scores as ``np.arange(len(points))`` without gathering copies of them); ``tree``
    is a KD-tree over all ``points``, whose ``knn`` nearest neighbours of a seed complete its
    minimal sample.
    Batches stop early once the best subset score makes a miss unlikely (adaptive stopping:
    ``(1 - w·w_local)^k < 1 - confidence`` with w the best inlier fraction).
    """
    mod = SHAPES[shape]
    if sub is None:
        sp, sn, se, sc = points, normals, eps, cos_min
    else:
        sp, sn, se, sc = points[sub], normals[sub], eps[sub], cos_min[sub]
    cos_tol = float(np.median(sc))
    best_scores = np.zeros(0)
    best_params: list[dict] = []
    tried = 0
    for _ in range(max_batches):
        hyp, ok = _sample(mod, points, normals, tree, sub, knn, batch, rng, cos_tol, radius_range)
        tried += batch
        if ok.any():
            hyp = {key: value[ok] for key, value in hyp.items()}
            scores = scores_by_block(mod, hyp, sp, sn, se, sc)[1]
            top = np.argsort(-scores)[:3]
            best_scores = np.r_[best_scores, scores[top]]
            best_params += [one(hyp, int(t)) for t in top]
        if len(best_scores):
            w = best_scores.max() / len(sp)  # MSAC score ≈ 0.6 × inlier count; conservative
            p_good = max(w * 0.5, 1e-6)
            if (1.0 - p_good) ** tried < 1.0 - confidence:
                break
    if not best_params:
        return None
    order = np.argsort(-best_scores)[:3]
    fits = []
    for k in order:
        params = best_params[int(k)]
        mask, score = score_single(shape, params, points, normals, eps, cos_min)
        fits.append((score, params, mask))
    score, params, mask = max(fits, key=lambda f: f[0])
    for _ in range(refine_rounds):
        if mask.sum() < mod.N_SAMPLES + 3:
            break
        new = mod.refine(points[mask], normals[mask], params)
        if shape != "plane" and not radius_range[0] <= new["radius"] <= radius_range[1]:
            break
        new_mask, new_score = score_single(shape, new, points, normals, eps, cos_min)
        if new_score < score:
            break
        params, mask, score = new, new_mask, new_score
    return ShapeFit(shape, params, mask, score, int(mask.sum()))


def fit_shape(
    shape: str,
    points: np.ndarray,
    normals: np.ndarray,
    *,
    threshold_m: float,
    normal_tol_deg: float = 25.0,
    radius_range_m: tuple[float, float] = (0.005, 3.0),
    knn: int = 24,
    max_points: int = 20000,
    rng: np.random.Generator | int | None = None,
):
    """Fit one plane, cylinder or sphere to oriented points by RANSAC plus least-squares refit.

    Parameters
    ----------
    shape : {"plane", "cylinder", "sphere"}
    points, normals : (N, 3) float arrays
        Coordinates (m) and unit normals (sign ignored). Any float dtype; any offset from the
        origin (the fit runs on centred data).
    threshold_m : float, > 0
        Largest point-to-surface distance of an inlier, m.
    normal_tol_deg : float
        Largest angle between a point normal and the surface normal of an inlier, degrees.
    radius_range_m : (float, float)
        Accepted radii (cylinder, sphere), m; hypotheses outside are discarded.
    rng : numpy.random.Generator or int, optional
        Randomness source; a seed gives reproducible output.

    Returns
    -------
    ShapeFit or FitFailure
        ``FitFailure`` is falsy and says why (unknown shape, too few points, no consensus).
    """
    from .._kdtree import cKDTree
    from ._failure import FitFailure

    if shape not in SHAPES:
        return FitFailure(f"unknown shape {shape!r}; choose from {sorted(SHAPES)}")
    pts = np.asarray(points, dtype=np.float64)
    nrm = np.asarray(normals, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 3 or nrm.shape != pts.shape:
        return FitFailure(f"points and normals must both be (N, 3), got {pts.shape}, {nrm.shape}")
    need = SHAPES[shape].N_SAMPLES + 3
    if len(pts) < need:
        return FitFailure(f"{len(pts)} points, need >= {need}")
    rng = np.random.default_rng(rng)
    centre = pts.mean(axis=0)
    local = pts - centre
    nrm = nrm / np.maximum(np.linalg.norm(nrm, axis=1, keepdims=True), 1e-12)
    eps = np.full(len(pts), float(threshold_m))
    cos_min = np.full(len(pts), float(np.cos(np.deg2rad(normal_tol_deg))))
    sub = rng.choice(len(pts), max_points, replace=False) if len(pts) > max_points else None
    fit = best_fit(
        shape,
        local,
        nrm,
        eps,
        cos_min,
        sub=sub,
        tree=cKDTree(local),
        knn=knn,
        rng=rng,
        radius_range=radius_range_m,
        max_batches=20,
    )
    if fit is None or fit.count < need:
        return FitFailure(f"no {shape} hypothesis found consensus among {len(pts)} points")
    params = dict(fit.params)
    if shape == "plane":
        params["offset"] = float(params["offset"] - params["normal"] @ centre)
    elif shape == "cylinder":
        params["axis_point"] = params["axis_point"] + centre
    else:
        params["center"] = params["center"] + centre
    return ShapeFit(shape, params, fit.inliers, fit.score, fit.count)
