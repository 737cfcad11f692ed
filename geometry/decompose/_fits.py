"""What the stages of the decomposition share: the record of one fit, per-point thresholds.

A fit (`_Found`) is mutable on purpose: consolidation and the final refits move points between
fits and refit them in place, and the stages pass one list of fits along.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..fit import ransac
from ..fit.model import ShapeParams
from ..noise import NOISE_MODELS, nearest_sensor_distance
from .params import ExtractParams


@dataclass(eq=False)
class _Found:
    """One fit as the stages pass it on (mutable: later stages move points and refit).

    ``params`` are the fit module's parameters (`afford.geometry.fit`); ``raw`` indexes the
    valid raw points, ``voxels`` the voxel cloud of the coarse pass (or the fine voxels of the
    thin pass), None once only raw points count. ``segment`` is the segment Algorithm 1 ran
    on, ``seed`` the seed of the iteration that found it. ``layer_group``: the layers that
    consolidation splits off one plane at a step edge share this id (-1: none), and fits of
    one group are never merged or absorbed into each other again.
    """

    shape: str
    params: ShapeParams
    raw: np.ndarray
    voxels: np.ndarray | None
    segment: int
    seed: int
    layer_group: int = -1


def _thresholds(z, params: ExtractParams, *, floor_m: float = 0.0):
    """Inlier distance threshold (m) and cosine of the normal tolerance at ranges ``z`` (m)."""
    sigma = NOISE_MODELS[params.sensor].sigma(z)
    eps = np.clip(params.eps_sigmas * sigma, max(params.eps_min_m, floor_m), params.eps_max_m)
    t = np.clip((z - 1.5) / 2.0, 0.0, 1.0)
    tol = np.deg2rad(
        params.normal_tol_deg + t * (params.normal_tol_far_deg - params.normal_tol_deg)
    )
    return eps, np.cos(tol)


def _normal_radius(z, params: ExtractParams):
    """Normal-estimation radius per point: wide enough to span several quantisation steps."""
    q = NOISE_MODELS[params.sensor].quant_per_m * z**2
    r = np.clip(4.0 * q, max(params.normal_radius_m, 2.5 * params.voxel_m), 0.15)
    levels = np.array([0.035, 0.06, 0.1, 0.15])  # few levels: one normal pass each
    return levels[np.minimum(np.searchsorted(levels, r), len(levels) - 1)].clip(min=r.min())


#: Range (m) assumed for every point when the sensor positions are unknown.
UNKNOWN_RANGE_M = 1.5


def _ranges(points, cams):
    """Distance of each point to the nearest sensor, m; ``cams=None`` (unknown) gives
    UNKNOWN_RANGE_M everywhere, so thresholds stay at a mid-range noise level; a callable
    (`afford.geometry.noise.NoiseRangeField`, a bare cloud's range read from its noise) is
    asked."""
    if cams is None:
        return np.full(len(points), UNKNOWN_RANGE_M)
    if callable(cams):
        return cams(points)
    return nearest_sensor_distance(points, cams)


def _at_most(idx: np.ndarray, k: int, rng: np.random.Generator) -> np.ndarray:
    """``idx`` itself when it has at most ``k`` entries, else ``k`` of them drawn at random."""
    return idx if len(idx) <= k else rng.choice(idx, k, replace=False)


def _seed_for(seed: int, *keys: int) -> int:
    """A seed derived from ``seed`` and ``keys`` (segment, iteration): one stream per loop."""
    return int(np.random.SeedSequence([seed, *(k % 2**32 for k in keys)]).generate_state(1)[0])


def _radii(shape: str, radius_range_m, params: ExtractParams) -> tuple[float, float]:
    """Accepted radii of ``shape``: the pass's cylinder range, narrowed for spheres."""
    if shape != "sphere":
        return radius_range_m
    lo, hi = params.sphere_radius_range_m
    return (max(lo, radius_range_m[0]), min(hi, radius_range_m[1]))


def _knn(shape: str, params: ExtractParams) -> int:
    """Sampling neighbourhood: curved shapes need their two samples further apart, or the
    axis (the cross product of two noisy, nearly parallel normals) is noise."""
    return params.knn if shape == "plane" else 3 * params.knn


def _distance_to(found: _Found, points: np.ndarray) -> np.ndarray:
    """Distance (m) of (N, 3) ``points`` to the surface of ``found``."""
    return ransac.distance(found.shape, found.params, points)


def _members(labels: np.ndarray, n: int):
    """``(label, indices)`` for each label 0..n-1 that occurs: one sort, not n scans."""
    # a stable sort of 16-bit keys is a radix sort, faster than a sort of 32-bit labels; a
    # stable order is unique, so the indices are the same
    keys = labels.astype(np.int16) if n < np.iinfo(np.int16).max else labels
    order = np.argsort(keys, kind="stable")
    sorted_labels = labels[order]
    starts = np.searchsorted(sorted_labels, np.arange(n))
    ends = np.searchsorted(sorted_labels, np.arange(n), side="right")
    for i in np.flatnonzero(ends > starts):
        yield int(i), order[starts[i] : ends[i]]


def _labels_of(found: list[_Found], n: int) -> np.ndarray:
    """(n,) int32 labels: the index in ``found`` of the fit holding each raw point, or -1."""
    labels = np.full(n, -1, dtype=np.int32)
    for i, f in enumerate(found):
        labels[f.raw] = i
    return labels


def _set_raw(found: list[_Found], raw_label: np.ndarray) -> None:
    """Give each fit the raw points ``raw_label`` assigns to it."""
    for f in found:
        f.raw = np.zeros(0, dtype=np.intp)
    for i, members in _members(raw_label, len(found)):
        found[i].raw = members


def _same_layer_group(a: _Found, b: _Found) -> bool:
    """Were ``a`` and ``b`` split apart at a step edge (and so must stay apart)?

    Only while both are still planes: the layers of a step edge are plane layers, and a layer
    that a later step found to be a cylinder (the top of a pipe that RANSAC took for a plane
    and `split_steps` cut into strips) is a curved surface that its sibling strips may belong
    to. Which of the two fits a merge keeps, and so whether a merged cylinder kept the group,
    hung on a tie that float32 rounding of the cloud flipped (issue 14).
    """
    if a.shape != "plane" or b.shape != "plane":
        return False
    return a.layer_group >= 0 and a.layer_group == b.layer_group
