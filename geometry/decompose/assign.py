"""Assignment: every valid input point labelled with the coarse-pass primitive it lies on.

Algorithm 1 runs on the voxel cloud; labels must refer to the input file, so each raw point
joins the fit of its voxel (or of a neighbouring voxel) when it lies within its own distance
threshold of that fit's surface.
"""

from __future__ import annotations

import numpy as np

from .._kdtree import cKDTree
from ._fits import _distance_to, _Found, _members


def _assign_raw(raw, eps_raw, vox, inverse, found: list[_Found], voxel_m: float) -> np.ndarray:
    """Label every raw point with the primitive its voxel (or a neighbouring voxel) belongs to."""
    vox_label = np.full(len(vox), -1, dtype=np.int32)
    for i, f in enumerate(found):
        vox_label[f.voxels] = i
    cand = vox_label[inverse]
    out = np.full(len(raw), -1, dtype=np.int32)
    for i, sel in _members(cand, len(found)):
        ok = _distance_to(found[i], raw[sel]) <= eps_raw[sel]
        out[sel[ok]] = i
    # points whose own voxel is unlabelled or rejected: try the nearest labelled voxels
    rest = np.flatnonzero(out < 0)
    labelled = np.flatnonzero(vox_label >= 0)
    if len(rest) and len(labelled):
        k = 4
        dist, nb = cKDTree(vox[labelled]).query(
            raw[rest], k=k, distance_upper_bound=2 * voxel_m, workers=-1
        )
        best = np.full(len(rest), np.inf)
        best_label = np.full(len(rest), -1, dtype=np.int32)
        hit = np.isfinite(dist)
        nb_label = np.full(nb.shape, -1, dtype=np.int32)
        nb_label[hit] = vox_label[labelled[nb[hit]]]
        for i in np.unique(nb_label[nb_label >= 0]):
            rows = np.flatnonzero((nb_label == i).any(axis=1))
            d = _distance_to(found[i], raw[rest[rows]])
            better = (d <= eps_raw[rest[rows]]) & (d < best[rows])
            best[rows[better]] = d[better]
            best_label[rows[better]] = i
        out[rest] = best_label
    return out
