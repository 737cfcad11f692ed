"""Plane fits of one surface joined after the pixel assignment.

Region merging on the cell graph (`grow.merge_regions`) joins regions that touch through free
cells; a floor seen between the legs of a chair, or a wall behind a monitor, comes out of it in
pieces, separated by cells another primitive took. Two plane fits are joined here when their
cells come within ``gap_cells`` of each other in the image, their normals are within
``angle_deg``, and one plane fitted to the union of their pixels holds each one's pixels within
their thresholds about as well as its own plane does (at least ``keep`` of its inlier share):
the points path's test (`afford.geometry.decompose.merge`), on the image grid instead of a
KD-tree. Departure from CAPE and PEAC, which report such pieces as separate planes.
"""

from __future__ import annotations

import numpy as np

from ..fit import plane as plane_fit
from ..fit import ransac
from .refine import dilate_cells, members_of

#: Pixels per fit the merge test uses at most.
SAMPLE = 4000


def merge_planes(
    fits: list,
    label: np.ndarray,
    points: np.ndarray,
    eps_m: np.ndarray,
    cell_shape: tuple[int, int],
    *,
    gap_cells: int,
    angle_deg: float,
    keep: float = 0.9,
) -> tuple[list, np.ndarray]:
    """``fits`` (with ``shape``, ``params``, ``cells``) and the pixel ``label`` with pieces of
    one plane joined; merged fits take the union of cells and the refitted plane."""
    cos_t = np.cos(np.deg2rad(angle_deg))
    members = members_of(label, len(fits))

    def sample(idx: np.ndarray) -> np.ndarray:
        return idx[:: max(1, len(idx) // SAMPLE)]

    def share(params: dict, idx: np.ndarray) -> float:
        if not len(idx):
            return 0.0
        return float(
            np.mean(
                np.abs(ransac.distance("plane", params, np.take(points, idx, axis=0))) <= eps_m[idx]
            )
        )

    reach = []
    for f in fits:
        reach.append(dilate_cells(f.cells, cell_shape, gap_cells) if gap_cells else f.cells)
    alive = [f.shape == "plane" and len(m) > 0 for f, m in zip(fits, members, strict=True)]
    # a fit's version counts its merges; a pair tested and left apart stays apart until one of
    # its fits changes (the test reads nothing else), so a later round does not refit it again
    version = [0] * len(fits)
    apart: set[tuple[int, int, int, int]] = set()
    shares: dict[tuple[int, int], float] = {}

    def own_share(k: int, idx: np.ndarray) -> float:  # its own plane's, on its own sample
        if (k, version[k]) not in shares:
            shares[k, version[k]] = share(fits[k].params, idx)
        return shares[k, version[k]]

    changed = True
    while changed:
        changed = False
        order = sorted((k for k in range(len(fits)) if alive[k]), key=lambda k: -len(members[k]))
        for i in order:
            if not alive[i]:
                continue
            for j in order:
                if j == i or not alive[j] or not alive[i]:
                    continue
                a, b = fits[i], fits[j]
                if abs(float(np.dot(a.params["normal"], b.params["normal"]))) < cos_t:
                    continue
                if not (reach[i] & b.cells).any():
                    continue
                tested = (i, j, version[i], version[j])
                if tested in apart:
                    continue
                sa, sb = sample(members[i]), sample(members[j])
                both = np.concatenate([sa, sb])
                q = points[both]
                union = plane_fit.refine(q, q, a.params)
                held = share(union, sa) >= keep * own_share(i, sa) and share(
                    union, sb
                ) >= keep * own_share(j, sb)
                if not held:
                    apart.add(tested)
                    continue
                version[i] += 1
                a.params = union
                a.cells = a.cells | b.cells
                reach[i] = reach[i] | reach[j]
                members[i] = np.concatenate([members[i], members[j]])
                members[j] = members[j][:0]
                alive[j] = False
                changed = True
    kept = [k for k in range(len(fits)) if alive[k] or fits[k].shape != "plane"]
    remap = np.full(len(fits) + 1, -1, dtype=np.int64)
    out = np.full(len(label), -1, dtype=np.int64)
    for new, k in enumerate(kept):
        out[members[k]] = new
        remap[k] = new
    return [fits[k] for k in kept], out
