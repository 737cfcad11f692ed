"""Splitting one fitted plane into the parallel layers of a step edge.

A cabinet door standing 2 cm proud of its carcass lies within the distance threshold of the
carcass plane at 2 m (3.5 σ of Kinect depth noise is 2 cm there), so RANSAC returns door and
carcass as one plane. Single points cannot tell the layers apart, but the mean offset of the
points in a few-centimetre cell of the plane is known to a millimetre: the layers show as regions
of cells whose mean offsets agree, separated by a jump. `split_steps` links neighbouring cells
whose mean offsets agree within their standard errors (and within half the smallest step) and
keeps the connected regions large enough to be surfaces of their own.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import ndimage
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import cKDTree

from .voxel import group_keys


def _in_plane_basis(normal: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    helper = np.array([1.0, 0.0, 0.0]) if abs(normal[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    a1 = np.cross(normal, helper)
    a1 /= np.linalg.norm(a1)
    return a1, np.cross(normal, a1)


def split_steps(
    points: npt.ArrayLike,
    normal: npt.ArrayLike,
    offset: float,
    *,
    cell_m: float = 0.04,
    step_m: float = 0.01,
    min_cell_points: int = 8,
    min_points: int = 150,
    min_fraction: float = 0.05,
    max_spread: float = 1.4,
) -> npt.NDArray[np.int32]:
    """Layer of each point of a plane fit, or all zeros when the plane has no step edge.

    Parameters
    ----------
    points : (N, 3) array
        The plane's points, m.
    normal, offset : unit (3,) array and float
        The fitted plane ``normal · x + offset = 0``.
    cell_m : float
        Side of the square cells in the plane whose mean offsets are compared, m.
    step_m : float
        Smallest step that splits the plane, m: neighbouring cells stay linked while their mean
        offsets differ by less than half of it, or by less than three standard errors of the
        difference (so far, noisy surfaces are not cut by noise).
    min_cell_points : int
        Cells with fewer points take no part in the linking.
    max_spread : float
        Nor do cells whose offsets spread more than this many times the median cell's (cells
        on an edge hold points of both layers; linked, they would join the layers).
    min_points, min_fraction : int, float
        A layer must hold at least this many points and this fraction of the plane.

    Returns
    -------
    (N,) int32 array
        Layer index 0, 1, ... per point (largest layer first). Points of cells outside any
        layer (cells straddling the edge, sparse cells) take the layer of the nearest layer cell.
    """
    p = np.asarray(points, dtype=np.float64)
    n = np.asarray(normal, dtype=np.float64)
    none = np.zeros(len(p), dtype=np.int32)
    if len(p) < 2 * min_points:
        return none
    d = p @ n + offset
    a1, a2 = _in_plane_basis(n)
    ij = np.floor(np.stack([p @ a1, p @ a2], axis=1) / cell_m).astype(np.int64)
    ij -= ij.min(axis=0)
    width = int(ij[:, 1].max()) + 2
    keys, cell_of, count = group_keys(ij[:, 0] * width + ij[:, 1])
    mean = np.bincount(cell_of, weights=d) / count
    var = np.bincount(cell_of, weights=(d - mean[cell_of]) ** 2) / np.maximum(count - 1, 1)
    se2 = var / count
    solid = count >= min_cell_points
    # a cell straddling an edge holds a mixture of both layers: its spread gives it away
    sd = np.sqrt(var)
    solid &= sd <= max_spread * np.median(sd[solid]) if solid.any() else solid
    # links to the right (+1 in j) and up (+1 in i) neighbours, found by key lookup
    src, dst = [], []
    for shift in (1, width):
        pos = np.searchsorted(keys, keys + shift)
        pos = np.minimum(pos, len(keys) - 1)
        hit = keys[pos] == keys + shift
        a, b = np.flatnonzero(hit), pos[hit]
        ok = solid[a] & solid[b]
        a, b = a[ok], b[ok]
        tol = np.maximum(0.5 * step_m, 3.0 * np.sqrt(se2[a] + se2[b]))
        agree = np.abs(mean[a] - mean[b]) <= tol
        src.append(a[agree])
        dst.append(b[agree])
    src, dst = np.concatenate(src), np.concatenate(dst)
    m = len(keys)
    graph = coo_matrix((np.ones(len(src)), (src, dst)), shape=(m, m))
    _, comp = connected_components(graph, directed=False)
    comp = np.where(solid, comp, -1)
    pts_per = np.bincount(comp[comp >= 0], weights=count[comp >= 0])
    big = np.flatnonzero(pts_per >= max(min_points, min_fraction * len(p)))
    if len(big) < 2:
        return none
    # two layers only count as a step when their mean offsets differ by at least step_m;
    # otherwise the cut is noise along a surface and the plane stays whole
    layer_offset = np.array([np.average(mean[comp == c], weights=count[comp == c]) for c in big])
    if np.ptp(layer_offset) < step_m:
        return none
    big = big[np.argsort(-pts_per[big], kind="stable")]
    rank = np.full(int(comp.max()) + 1, -1, dtype=np.int64)
    rank[big] = np.arange(len(big))
    cell_layer = np.where(comp >= 0, rank[np.maximum(comp, 0)], -1)
    ci, cj = keys // width, keys % width
    cell_layer = _cut_necks(cell_layer, ci, cj, count, max(min_points, min_fraction * len(p)))
    out = cell_layer[cell_of].astype(np.int32)
    inside = cell_layer >= 0
    if not inside.all():
        # A point of an edge cell joins, among the layers of the nearest layer cells, the one
        # whose offset is nearest its own: an edge cell holds points of both sides.
        n_layers = int(cell_layer.max()) + 1
        level = np.bincount(cell_layer[inside], weights=(mean * count)[inside], minlength=n_layers)
        level /= np.bincount(cell_layer[inside], weights=count[inside], minlength=n_layers)
        centres = np.stack([ci, cj], axis=1).astype(np.float64)
        k = min(8, int(inside.sum()))
        _, near = cKDTree(centres[inside]).query(centres[~inside], k=k)
        near = near.reshape(int((~inside).sum()), k)
        options = cell_layer[inside][near]  # (edge cells, k) candidate layers
        row = np.full(len(keys), -1)
        row[~inside] = np.arange(int((~inside).sum()))
        pts = np.flatnonzero(~inside[cell_of])
        cand = options[row[cell_of[pts]]]  # (points, k)
        pick = np.argmin(np.abs(level[cand] - d[pts, None]), axis=1)
        out[pts] = cand[np.arange(len(pts)), pick]
    return out


def _cut_necks(cell_layer, ci, cj, count, min_points: float) -> np.ndarray:
    """Split each layer where it narrows to a neck of one or two cells.

    Panels of one front (two doors) lie at one offset, separated by a reveal where the carcass
    shows; occlusion and edge pixels can bridge the reveal for a few cells. Eroding a layer's
    cells by one cell breaks such bridges; a layer that falls into two or more pieces of at
    least ``min_points`` points is split, its eroded cells going to the nearest piece.
    """
    grid = np.full((int(ci.max()) + 1, int(cj.max()) + 1), -1, dtype=np.int64)
    grid[ci, cj] = cell_layer
    out = cell_layer.copy()
    next_id = int(cell_layer.max()) + 1
    for k in range(int(cell_layer.max()) + 1):
        pieces, n = ndimage.label(ndimage.binary_erosion(grid == k, structure=np.ones((3, 3))))
        if n < 2:
            continue
        piece = pieces[ci, cj]
        mine = cell_layer == k
        pts = np.bincount(piece[mine], weights=count[mine], minlength=n + 1)
        big = np.flatnonzero(pts[1:] >= min_points) + 1
        if len(big) < 2:
            continue
        keep = mine & np.isin(piece, big)
        centres = np.stack([ci, cj], axis=1).astype(np.float64)
        _, nearest = cKDTree(centres[keep]).query(centres[mine])
        new_id = np.full(n + 1, -1, dtype=out.dtype)  # piece -> layer: the largest keeps k
        new_id[big] = np.r_[k, np.arange(next_id, next_id + len(big) - 1)]
        next_id += len(big) - 1
        out[mine] = new_id[piece[keep][nearest]]
    return out
