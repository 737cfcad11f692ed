"""The final refits on the raw points, and the typed primitives with their properties.

Algorithm 1's models are fitted on voxels with thresholds that grow with range; the
primitives handed to the rules are refitted on the raw points each one labels: planes by robust
total least squares on a support that includes the unlabelled points around them, cylinders
along the sensor rays (the maximum-likelihood fit under range noise), thin ones on a support
gathered by ray geometry, and any thicker than 3 cm whose inliers hold only an arc of a fuller
wall on that wall (`afford.geometry.fit.full_wall`: an oval pipe). Departure from the paper,
which reports the RANSAC models.
"""

from __future__ import annotations

import numpy as np

from ..fit import cylinder as cylinder_fit
from ..fit import full_wall, ransac
from ..fit import plane as plane_fit
from ..noise import NOISE_MODELS
from ..primitives import Cylinder, Plane, Sphere
from ..properties import build_primitive, floor_height
from ._fits import _Found, _radii, _set_raw
from .params import ExtractParams

#: Cylinders whose geometric refit is at most this thick get the thin-cylinder ray refit
#: (`_thin_refit`): up to here the radius is within a few σ of the range noise at 1-3 m.
THIN_REFIT_RADIUS_M = 0.03


def _final_refit(
    f: _Found,
    raw: np.ndarray,
    origins: np.ndarray | None,
    params: ExtractParams,
    *,
    free: np.ndarray | None = None,
    eps_raw: np.ndarray | None = None,
) -> None:
    """Refit ``f.params`` on the raw points ``f.raw`` (in place).

    Planes: robust TLS on ``f.raw`` and the unlabelled raw points ``free`` within the plane's
    inlier threshold ``eps_raw`` and its extent (`_plane_support`). Cylinders and spheres: a
    geometric refit; then, for cylinders whose
    points record their sensor (``origins``), the maximum-likelihood refit along the sensor
    rays, on a support gathered by ray geometry from ``f.raw`` and the unlabelled raw points
    ``free`` when the cylinder is thin (`_thin_refit`); for thicker ones, the full-wall refit
    on ``f.raw`` and the nearby ``free`` points (`_full_wall`).
    """
    if len(f.raw) < 50:
        return
    if f.shape == "plane":
        f.params = plane_fit.refine_robust(raw[f.raw], f.params)
        idx = _plane_support(f, raw, free, eps_raw)  # about the refitted plane
        if len(idx) - len(f.raw) >= max(20, 0.02 * len(f.raw)):  # else the same plane
            f.params = plane_fit.refine_robust(raw[idx], f.params)
        return
    mod = ransac.SHAPES[f.shape]
    refit = mod.refine(raw[f.raw], np.zeros((len(f.raw), 3)), f.params)
    if f.shape == "cylinder" and origins is not None and np.isfinite(origins[f.raw]).all():
        # the thinner of the RANSAC and the geometric fit starts it: clutter inflates a
        # geometric refit (a 2 cm rail read as 4.4 cm), noise only shrinks it
        start = refit if refit["radius"] <= f.params["radius"] else f.params
        thin = _thin_refit(f, raw, origins, free, start, params)
        if thin is not None:
            refit = thin
        else:
            o = origins[f.raw]
            sigma = NOISE_MODELS[params.sensor].sigma(np.linalg.norm(raw[f.raw] - o, axis=1))
            along = cylinder_fit.refine_along_rays(raw[f.raw], o, sigma, refit)
            # the geometric fit reads thin radii up to ~30 % small; a ray fit far
            # from it is the noise speaking (a 2 cm post at 3 m), not a correction
            if abs(along["radius"] - refit["radius"]) <= 0.5 * refit["radius"]:
                refit = along
    if f.shape == "cylinder" and refit["radius"] > THIN_REFIT_RADIUS_M:
        wall = _full_wall(f, raw, free, refit)
        if wall is not None:
            refit = wall
    lo, hi = _radii(f.shape, params.radius_range_m, params)
    # The range bounds hypotheses; a refit may measure a hypothesis at the bound a little
    # beyond it (a 1 cm handle at 0.98 cm, where RANSAC could only return >= 1 cm): only a
    # refit far outside, a collapse or a runaway, keeps the hypothesis.
    if 0.8 * lo <= refit["radius"] <= 1.25 * hi:
        f.params = refit


def _full_wall(f: _Found, raw, free, start: dict) -> dict | None:
    """`full_wall.refit_full_wall` of a cylinder on its raw points and the unlabelled ones
    (``free``) in their bounding box grown by `full_wall.FULL_WALL_WINDOW` radii, or None
    (no fuller wall; or a radius beyond 0.8-1.25 times the start's: a different surface)."""
    own = raw[f.raw]
    cand = np.zeros((0, 3))
    if free is not None and len(free):
        grow = full_wall.FULL_WALL_WINDOW * float(start["radius"])
        lo, hi = own.min(axis=0) - grow, own.max(axis=0) + grow
        q = raw[free, 0]  # x first: most free points are far off, and one column is cheap
        near = free[(q >= lo[0]) & (q <= hi[0])]
        cand = raw[near]
        cand = cand[np.all((cand >= lo) & (cand <= hi), axis=1)]
    wall = full_wall.refit_full_wall(own, cand, start, seed=f.seed)
    if wall is None or not 0.8 <= wall["radius"] / float(start["radius"]) <= 1.25:
        return None
    return wall


def _plane_support(f: _Found, raw, free, eps_raw) -> np.ndarray:
    """``f.raw`` and the unlabelled raw points within the plane's threshold and in the
    rectangle its own points span (in a basis of the plane).

    The points a plane loses are not a random sample: at 3 m (σ ≈ 1.7 cm, depth steps of
    2.9 cm) those that noise put beyond the threshold of the fit as it stood during
    assignment stay unlabelled, and a refit without them tilts (a 0.55 m box side seen at
    3 m: 2.1° off on its own points, 0.7° with them).
    """
    if free is None or eps_raw is None or not len(free):
        return f.raw
    normal = np.asarray(f.params["normal"], dtype=np.float64)
    dist = raw[free] @ normal + f.params["offset"]
    near = free[np.abs(dist) <= eps_raw[free]]
    if not len(near):
        return f.raw
    u, v = cylinder_fit.orthonormal(normal)
    basis = np.stack([u, v], axis=1)
    own = raw[f.raw[:: max(1, len(f.raw) // 20000)]] @ basis
    lo, hi = own.min(axis=0), own.max(axis=0)
    q = raw[near] @ basis
    near = near[np.all((q >= lo) & (q <= hi), axis=1)]
    return np.concatenate([f.raw, near])


#: A thin refit may turn the axis this far from the starting fit (`_thin_refit`) ...
THIN_REFIT_MAX_TURN_DEG = 10.0
#: ... or further, onto the fit's points' principal direction: to within this angle, when
#: the points are at least THIN_REFIT_MIN_ELONGATION times longer than wide (RMS spread).
THIN_REFIT_PRINCIPAL_TOL_DEG = 5.0
THIN_REFIT_MIN_ELONGATION = 3.0


def _principal_direction(points: np.ndarray) -> tuple[np.ndarray, float]:
    """Unit direction of largest spread of (N, 3) ``points`` and the ratio of the RMS
    spreads along it and along the next direction (the elongation, >= 1)."""
    centred = points - points.mean(axis=0)
    w, v = np.linalg.eigh(centred.T @ centred)
    return v[:, -1], float(np.sqrt(w[-1] / max(w[-2], 1e-18)))


def _axis_plausible(own: np.ndarray, start_axis, new_axis) -> bool:
    """Is a thin refit's axis a correction of ``start_axis``, not a runaway?

    Within `THIN_REFIT_MAX_TURN_DEG` of the start; or, for an elongated fit, within
    `THIN_REFIT_PRINCIPAL_TOL_DEG` of its points' principal direction and nearer to it than
    the start: the extent of the points is evidence of the axis independent of both fits. A
    chair leg whose RANSAC axis came out 13° off (radius 2.5 cm for 1.5 cm) is refitted to
    2.4° from the truth, 2° from its points' direction: an 11° turn the bare angle rejected.
    """
    turn = abs(float(np.dot(new_axis, start_axis)))
    if turn >= np.cos(np.deg2rad(THIN_REFIT_MAX_TURN_DEG)):
        return True
    direction, elongation = _principal_direction(own[:: max(1, len(own) // 5000)])
    to_new = abs(float(np.dot(direction, new_axis)))
    return (
        elongation >= THIN_REFIT_MIN_ELONGATION
        and to_new >= np.cos(np.deg2rad(THIN_REFIT_PRINCIPAL_TOL_DEG))
        and to_new > abs(float(np.dot(direction, start_axis)))
    )


def _thin_refit(f: _Found, raw, origins, free, start: dict, params: ExtractParams) -> dict | None:
    """`cylinder.refine_thin_along_rays` of a thin cylinder, or None (not thin, or the result
    is implausible: radius beyond half or twice the starting one, or an axis turn that
    `_axis_plausible` rejects).

    Candidates are the fit's raw points and the unlabelled ones (``free``) in its bounding box
    grown by 5 cm: the silhouette points an inlier test against a too-thin fit dropped are
    unlabelled, not lost to another fit.
    """
    radius = float(start["radius"])
    if radius > THIN_REFIT_RADIUS_M:
        return None
    own = raw[f.raw]
    cand = np.zeros(0, dtype=np.intp)
    if free is not None and len(free):
        lo, hi = own.min(axis=0) - 0.05, own.max(axis=0) + 0.05
        q = raw[free, 0]  # x first: most free points are far off, and one column is cheap
        near = free[(q >= lo[0]) & (q <= hi[0])]
        q = raw[near]
        cand = near[np.all((q >= lo) & (q <= hi), axis=1)]
        cand = cand[np.isfinite(origins[cand]).all(axis=1)]
    idx = np.concatenate([f.raw, cand])
    pts, org = raw[idx], origins[idx]
    sigma = NOISE_MODELS[params.sensor].sigma(np.linalg.norm(pts - org, axis=1))
    members = np.zeros(len(idx), dtype=bool)
    members[: len(f.raw)] = True
    fit, _ = cylinder_fit.refine_thin_along_rays(pts, org, sigma, start, members=members)
    if not 0.5 * radius <= fit["radius"] <= 2.0 * radius:
        return None
    if not _axis_plausible(own, np.asarray(start["axis"]), np.asarray(fit["axis"])):
        return None
    return fit


def final_primitives(
    found: list[_Found],
    raw: np.ndarray,
    raw_label: np.ndarray,
    eps_raw: np.ndarray,
    *,
    origins: np.ndarray | None,
    cams: np.ndarray,
    cams_known: bool,
    up: np.ndarray,
    params: ExtractParams,
) -> tuple[list[Plane | Cylinder | Sphere], np.ndarray, float]:
    """The fits that label at least 3 raw points, refitted and typed.

    Returns the primitives (ids 0, 1, ... in the order of ``found``), the raw labels renumbered
    to those ids, and the floor height (m along ``up``) the heights are measured from.
    """
    _set_raw(found, raw_label)
    keep = [i for i, f in enumerate(found) if len(f.raw) >= 3]
    kept = [found[i] for i in keep]
    remap = np.full(len(found) + 1, -1, dtype=np.int32)  # the last entry maps label -1
    remap[keep] = np.arange(len(keep), dtype=np.int32)
    raw_label = remap[raw_label]
    h0 = floor_height(kept, raw, up)
    free = np.flatnonzero(raw_label < 0)  # raw points no fit labels
    for f in kept:  # final geometric refit on the raw points each fit labels
        _final_refit(f, raw, origins, params, free=free, eps_raw=eps_raw)
    primitives = [
        build_primitive(
            new_id,
            f.shape,
            f.params,
            raw[f.raw],
            up=up,
            cams=cams,
            floor=h0,
            seed=f.seed,
            segment=f.segment,
            eps=eps_raw[f.raw],
            cams_known=cams_known,
        )
        for new_id, f in enumerate(kept)
    ]
    return primitives, raw_label, h0
