"""Quantisation terraces merged back into the surface they sample.

A structured-light camera quantises disparity, so its depths come in levels a step
q(z) = z²/(f·b/step) apart (z²/315 m for a Kinect v1: 5 cm at 4 m). A wall seen obliquely
beyond ~2.5 m becomes a staircase of camera-facing terraces, each a flat strip whose normal is
the camera's optical axis, not the wall's. When the thresholds are too tight for the range (a
fused cloud without sensor positions, where the range is only estimated), RANSAC returns each
terrace as a plane: 15 strips of 0.2 m tilted 24° from the wall were measured on one.

The terraces of one view give themselves away: parallel strips (one normal, the optical axis)
that touch, whose offsets along that normal differ by whole multiples of one step, the step the
sensor model predicts at the range that step implies (z = sqrt(q / quant_per_m)). Such a set is
one surface: one plane is refitted on all their points (robust TLS), which recovers the wall's
own normal. Departure from Algorithm 1, which reports fits as found; used only when the sensor
positions are unknown (with them, the thresholds already span the step).
"""

from __future__ import annotations

import numpy as np

from .._kdtree import cKDTree
from ..components import connected_components
from ..fit import plane as plane_fit
from ..noise import NOISE_MODELS
from ._fits import _at_most, _Found
from .params import ExtractParams

#: Strips of one terrace set are parallel to within this angle, deg.
TERRACE_PARALLEL_DEG = 5.0
#: Offsets between strips are whole multiples of the step to within this fraction of it.
TERRACE_STEP_TOL = 0.25
#: Ranges (m) at which a detected step may be the sensor's quantisation step.
MIN_TERRACE_RANGE_M, MAX_TERRACE_RANGE_M = 0.8, 6.0


def terrace_step(offsets_m: np.ndarray, *, tol: float = TERRACE_STEP_TOL) -> float | None:
    """The common step (m) of which the gaps between sorted ``offsets_m`` are whole multiples,
    or None.

    The step is the smallest gap (adjacent terraces are one step apart); every gap must then
    lie within ``tol`` of a whole multiple of it, and the step is refined as the least-squares
    slope of the offsets on their integer levels.
    """
    c = np.sort(np.asarray(offsets_m, dtype=np.float64))
    gaps = np.diff(c)
    if len(gaps) == 0 or gaps.min() <= 0:
        return None
    step = float(gaps.min())
    levels = np.round((c - c[0]) / step)
    if np.abs((c - c[0]) / step - levels).max() > tol:
        return None
    if np.ptp(levels) == 0:
        return None
    centred = levels - levels.mean()
    return float(centred @ (c - c.mean()) / (centred @ centred))


def _groups(found: list[_Found], planes: list[int], raw, tol_m: float) -> np.ndarray:
    """Connected groups (one id per entry of ``planes``) of parallel plane fits that touch."""
    cos_par = np.cos(np.deg2rad(TERRACE_PARALLEL_DEG))
    rng = np.random.default_rng(0)
    samples = [raw[_at_most(found[i].raw, 2000, rng)] for i in planes]
    trees = [cKDTree(s) for s in samples]
    src, dst = [], []
    for a in range(len(planes)):
        na = found[planes[a]].params["normal"]
        for b in range(a + 1, len(planes)):
            if abs(float(na @ found[planes[b]].params["normal"])) < cos_par:
                continue
            if trees[a].query(samples[b][::4], k=1, distance_upper_bound=tol_m)[0].min() <= tol_m:
                src.append(a)
                dst.append(b)
    # labels as scipy.sparse.csgraph.connected_components(directed=False) numbers them
    return connected_components(len(planes), src, dst).astype(np.int32)


def merge_terraces(found: list[_Found], raw: np.ndarray, params: ExtractParams) -> list[_Found]:
    """Replace each set of quantisation terraces among the plane fits by one plane.

    A set is a connected group of parallel plane fits that touch (closer than the clustering
    tolerance), at least two, whose offsets along their common normal are whole multiples of
    one step (`terrace_step`) larger than the strips' own scatter about their planes, a step
    the sensor model makes at a range it sees (z = sqrt(step / quant_per_m) within
    `MIN_TERRACE_RANGE_M`-`MAX_TERRACE_RANGE_M`), and such that one plane refitted on all their
    points keeps 90 % of them within half a step plus 3 σ of the model at that range. The
    merged fit keeps the largest strip's record (seed, segment) and all the points.
    """
    model = NOISE_MODELS[params.sensor]
    if model.quant_per_m <= 0:
        return found
    planes = [i for i, f in enumerate(found) if f.shape == "plane" and len(f.raw) >= 20]
    if len(planes) < 2:
        return found
    group = _groups(found, planes, raw, params.cluster_tolerance_m)
    drop: set[int] = set()
    for g in np.unique(group):
        members = [planes[k] for k in np.flatnonzero(group == g)]
        if len(members) < 2:
            continue
        big = max(members, key=lambda i: len(found[i].raw))
        normal = np.asarray(found[big].params["normal"], dtype=np.float64)
        offsets = np.array([np.median(raw[found[i].raw] @ normal) for i in members])
        step = terrace_step(offsets)
        if step is None:
            continue
        # the range that step implies must be one the sensor sees, and the terraces must stand
        # apart by more than their own scatter (coplanar pieces of one surface, a rail and its
        # post in one vertical plane, have offsets that differ by nothing)
        z = np.sqrt(step / model.quant_per_m)
        thickness = np.median(
            [
                np.std(raw[found[i].raw] @ normal - off)
                for i, off in zip(members, offsets, strict=True)
            ]
        )
        if not (MIN_TERRACE_RANGE_M <= z <= MAX_TERRACE_RANGE_M and step >= thickness):
            continue
        union = np.concatenate([found[i].raw for i in members])
        pts = raw[_at_most(union, 20000, np.random.default_rng(0))]
        centre = pts.mean(axis=0)
        start_n = np.linalg.svd(pts - centre, full_matrices=False)[2][2]
        start = {"normal": start_n, "offset": float(-start_n @ centre)}
        fit = plane_fit.refine_robust(pts, start)
        band = 0.5 * step + 3.0 * float(model.sigma(z))
        if np.mean(np.abs(plane_fit.distance(fit, pts)) <= band) < 0.9:
            continue
        found[big].params = fit
        found[big].raw = union
        drop.update(i for i in members if i != big)
    return [f for i, f in enumerate(found) if i not in drop]
