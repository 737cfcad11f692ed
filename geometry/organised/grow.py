"""Plane regions grown on the cell graph, then merged (CAPE's region growing, PEAC's merging).

Seeds are taken in order of their cell's residual (best first); a region grows over 4-connected
planar cells whose normal is within ``plane_angle_deg`` of the region's and whose centroid is
within ``plane_eps_sigmas`` σ(z) of the region's plane, the plane refitted from the summed cell
moments each time the region doubles (CAPE [1]_ Sec. III-B grows with the seed's plane and
refits once; PEAC [2]_ refits on every merge). Regions that touch, or are separated by at most
one cell that no plane took (an occlusion shadow, a chair leg in front of a wall), are then
merged when one plane of their summed moments fits both within the noise, best pair first:
PEAC's agglomerative merging, restricted to the region graph.

Departures: CAPE picks seeds from the dominant bins of a normal histogram; the residual order
used here needs no histogram and seeds every region from its flattest cell. The merge test
is on the summed moments' residual instead of PEAC's MSE threshold in the raw depth units.

References
----------
.. [1] P. F. Proença, Y. Gao, IROS 2018 (see :mod:`.cells`).
.. [2] C. Feng, Y. Taguchi, V. R. Kamat, ICRA 2014 (see :mod:`.cells`).
"""

from __future__ import annotations

import numpy as np

from ..noise import NoiseModel
from ._grow_kernels import grow_planes_fill, grow_smooth_fill
from .cells import Cells, plane_of_moments


def grow_planes(
    cells: Cells,
    noise: NoiseModel,
    origin: np.ndarray,
    *,
    plane_angle_deg: float,
    plane_eps_sigmas: float,
    candidates: np.ndarray | None = None,
) -> np.ndarray:
    """Region id per cell (C,), -1 for cells in no region; ids 0.. in order of seeding.

    ``candidates`` (C,) bool restricts growth to those cells (default: the planar ones). The
    depth-first fill is compiled (`_grow_kernels.grow_planes_fill`); the refit on the summed
    moments each time a region doubles is called back here.
    """
    hc, wc = cells.shape
    allowed = cells.planar if candidates is None else candidates
    cos_t = float(np.cos(np.deg2rad(plane_angle_deg)))
    eps = plane_eps_sigmas * noise.sigma(cells.range_m)
    s_total = cells.sum
    s_outer = cells.outer
    order = np.flatnonzero(allowed)
    order = order[np.argsort(cells.rms[order] / noise.sigma(cells.range_m[order]))]

    def refit(m: np.ndarray) -> tuple[list[float], list[float]]:  # PEAC: the summed moments
        cnt = cells.count[m].sum(keepdims=True)
        mu, nn, _ = plane_of_moments(
            cnt, s_total[m].sum(axis=0)[None], s_outer[m].sum(axis=0)[None]
        )
        return (mu[0] + origin).tolist(), nn[0].tolist()

    return grow_planes_fill(
        hc, wc, order.astype(np.int64), _as_u8(allowed), _f8(cells.normal), _f8(cells.mean),
        _f8(eps), cos_t, refit,
    )  # fmt: skip


def _as_u8(mask: np.ndarray) -> np.ndarray:
    """A (C,) bool mask as contiguous uint8 (the kernels' view of it)."""
    return np.ascontiguousarray(mask, dtype=bool).view(np.uint8)


def _f8(a: np.ndarray) -> np.ndarray:
    return np.ascontiguousarray(a, dtype=np.float64)


def _region_adjacency(label: np.ndarray, shape: tuple[int, int], gap: int) -> np.ndarray:
    """Pairs (P, 2), a < b, sorted, of regions whose cells are within ``gap`` + 1 cells along
    a row or column, with only unlabelled cells between."""
    img = label.reshape(shape)
    lo_all, hi_all = [], []
    for axis in (0, 1):
        for step in range(1, gap + 2):
            a = np.take(img, np.arange(img.shape[axis] - step), axis=axis)
            b = np.take(img, np.arange(step, img.shape[axis]), axis=axis)
            between = np.ones(a.shape, dtype=bool)
            for k in range(1, step):
                mid = np.take(img, np.arange(k, img.shape[axis] - step + k), axis=axis)
                between &= mid < 0
            m = (a >= 0) & (b >= 0) & (a != b) & between
            lo_all.append(np.minimum(a[m], b[m]))
            hi_all.append(np.maximum(a[m], b[m]))
    n = int(label.max()) + 1 if label.size else 0
    key = np.unique(np.concatenate(lo_all).astype(np.int64) * n + np.concatenate(hi_all))
    return np.stack(np.divmod(key, max(n, 1)), axis=1)


def merge_regions(
    cells: Cells,
    label: np.ndarray,
    noise: NoiseModel,
    *,
    plane_angle_deg: float,
    planar_sigmas: float,
    gap_cells: int = 1,
) -> np.ndarray:
    """``label`` with neighbouring regions of one plane merged (PEAC's agglomerative step).

    A pair merges when the normals of its regions are within ``plane_angle_deg`` and the plane
    of their summed moments has an RMS residual of at most ``planar_sigmas`` σ at the pair's
    mean range; the pair with the smallest merged residual goes first, and the test is repeated
    on the merged region's neighbours (the pairs of regions unchanged since keep their test: it
    depends only on the two regions' moments).
    """
    label = label.copy()
    n_regions = int(label.max()) + 1 if len(label) and label.max() >= 0 else 0
    if n_regions < 2:
        return label
    ok = label >= 0
    cnt = np.bincount(label[ok], weights=cells.count[ok], minlength=n_regions)
    tot = np.stack([np.bincount(label[ok], weights=cells.sum[ok, k], minlength=n_regions)
                    for k in range(3)], axis=1)  # fmt: skip
    out = np.zeros((n_regions, 3, 3))
    np.add.at(out, label[ok], cells.outer[ok])
    parent = np.arange(n_regions)

    def roots_of() -> np.ndarray:  # the root of every region (pointer jumping)
        r = parent.copy()
        while True:
            up = r[r]
            if np.array_equal(up, r):
                return r
            r = up

    cos_t = np.cos(np.deg2rad(plane_angle_deg))
    # the pairs tested so far, by key a·n + b, sorted: mergeable, merged rms
    t_key = np.zeros(0, dtype=np.int64)
    t_good = np.zeros(0, dtype=bool)
    t_rms = np.zeros(0)
    changed = np.zeros(n_regions, dtype=bool)  # moments grown since their pairs were tested
    while True:
        roots = roots_of()
        pairs = _region_adjacency(roots[label] * ok - (~ok), cells.shape, gap_cells)
        if not len(pairs):
            break
        stale = changed[t_key // n_regions] | changed[t_key % n_regions]
        t_key, t_good, t_rms = t_key[~stale], t_good[~stale], t_rms[~stale]
        changed[:] = False
        key = pairs[:, 0] * n_regions + pairs[:, 1]
        pos = np.minimum(np.searchsorted(t_key, key), max(len(t_key) - 1, 0))
        todo = np.flatnonzero(~(t_key[pos] == key)) if len(t_key) else np.arange(len(key))
        if len(todo):
            a, b = pairs[todo, 0], pairs[todo, 1]
            # each region's normal once (numpy's eigh decomposes each matrix on its own)
            ends, at = np.unique(np.concatenate([a, b]), return_inverse=True)
            _, n_ends, _ = plane_of_moments(cnt[ends], tot[ends], out[ends])
            na, nb = n_ends[at[: len(a)]], n_ends[at[len(a) :]]
            mu, _, rms_new = plane_of_moments(cnt[a] + cnt[b], tot[a] + tot[b], out[a] + out[b])
            z = np.linalg.norm(mu, axis=1)  # moments are about the sensor
            good_new = (np.abs(np.einsum("ij,ij->i", na, nb)) >= cos_t) & (
                rms_new <= planar_sigmas * noise.sigma(z)
            )
            t_key = np.concatenate([t_key, key[todo]])
            t_good = np.concatenate([t_good, good_new])
            t_rms = np.concatenate([t_rms, rms_new])
            by_key = np.argsort(t_key)
            t_key, t_good, t_rms = t_key[by_key], t_good[by_key], t_rms[by_key]
        pos = np.searchsorted(t_key, key)
        good, rms = t_good[pos], t_rms[pos]
        if not good.any():
            break
        a, b = pairs[:, 0], pairs[:, 1]
        merged_any = False
        used: set[int] = set()
        for k in np.flatnonzero(good)[np.argsort(rms[good])].tolist():
            ra, rb = int(a[k]), int(b[k])
            if ra in used or rb in used:
                continue
            used.update((ra, rb))
            parent[rb] = ra
            cnt[ra] += cnt[rb]
            tot[ra] += tot[rb]
            out[ra] += out[rb]
            changed[ra] = True
            merged_any = True
        if not merged_any:
            break
    _, dense = np.unique(roots_of(), return_inverse=True)
    return np.where(ok, dense[np.maximum(label, 0)], -1)


def grow_smooth(
    cells: Cells,
    candidates: np.ndarray,
    noise: NoiseModel,
    *,
    smooth_angle_deg: float,
    eps_sigmas: float,
) -> np.ndarray:
    """Smooth segments (C,) over ``candidates``: a neighbour joins when its normal is within
    ``smooth_angle_deg`` of the current cell's and its centroid within ``eps_sigmas`` σ of the
    current cell's tangent plane (CAPE's growth, which lets the normal turn along a cylinder).
    Seeds in cell order; the fill is compiled (`_grow_kernels.grow_smooth_fill`).
    """
    hc, wc = cells.shape
    cos_t = float(np.cos(np.deg2rad(smooth_angle_deg)))
    eps = eps_sigmas * noise.sigma(cells.range_m)
    return grow_smooth_fill(
        hc, wc, _as_u8(candidates), _f8(cells.normal), _f8(cells.mean), _f8(eps), cos_t
    )
