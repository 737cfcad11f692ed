"""Consolidation: the pieces of one surface that the coarse and the thin pass returned apart
joined, step edges split, veils of flying pixels dropped.

Departure from the paper, whose Algorithm 1 reports each segment's fits as they come: on
recorded scenes a surface is often returned in pieces (cut by an occlusion shadow, found once by
each pass), and one plane fit can hold two layers of a step edge.

Step edges (`split_steps`). A cabinet door standing 2 cm proud of its carcass lies within the
distance threshold of the carcass plane at 2 m (3.5 σ of Kinect depth noise is 2 cm there), so
RANSAC returns door and carcass as one plane. Single points cannot tell the layers apart, but
the mean offset of the points in a few-centimetre cell of the plane is known to a millimetre:
the layers show as regions of cells whose mean offsets agree, separated by a jump.
`split_steps` links neighbouring cells whose mean offsets agree within their standard errors
(and within half the smallest step) and keeps the connected regions large enough to be surfaces
of their own.
"""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import numpy.typing as npt

from .._kdtree import cKDTree
from ..components import connected_components
from ..fit import plane as plane_fit
from ..voxel import group_keys
from ._fits import _at_most, _distance_to, _Found, _labels_of, _same_layer_group, _set_raw
from .edge import split_edge
from .fence import split_fence
from .merge import _bounds, _bounds_gap, _bounds_of, _merge_similar
from .params import ExtractParams
from .stick import stick_cylinder
from .terraces import merge_terraces


def _consolidate(found: list[_Found], raw, raw_label, eps_raw, cams, params: ExtractParams):
    """Join the pieces of one surface that the coarse and the fine pass returned apart.

    Fits of one shape with similar parameters merge (`_merge_similar` on the raw points: a rail
    or a leg found in two stubs, one by each pass), then small fits are absorbed by bigger ones
    that explain them (`_absorb`, repeated at the end until nothing moves). Without sensor
    positions (``cams`` None), sets of quantisation terraces are first merged into the plane
    they sample (`merge_terraces`) and cylinders that are the edge of two planes split into
    them (`split_edge`). Returns the fits and the raw labels.
    """
    _set_raw(found, raw_label)
    if cams is not None:
        found = [f for f in found if not _veil(f, raw, cams, params.max_incidence_deg)]
    else:  # no sensor positions: the range is estimated, and terraces may come back as planes
        found = merge_terraces(found, raw, params)
        # and a cylinder may be wrapped round the edge of two planes (a stair's riser, tread)
        thin = params.thin_max_radius_m
        found = [g for f in found for g in split_edge(f, raw, eps_raw, min_radius_m=thin)]
    found = [layer for f in found for layer in _layers(f, raw, params)]
    raw_label = _absorb(found, raw, _labels_of(found, len(raw)), eps_raw, params)
    _set_raw(found, raw_label)
    if cams is None:  # the rail and posts of a fence may have come back as one plane

        def stick(piece: _Found) -> bool:
            _stick_not_strip(piece, raw, eps_raw, params)
            return piece.shape == "cylinder"

        found = [s for f in found for s in split_fence(f, raw, params, stick)]
    for f in found:
        if f.shape == "plane":
            _stick_not_strip(f, raw, eps_raw, params)
    found = _merge_similar([f for f in found if len(f.raw)], raw, eps_raw, params, on="raw")
    raw_label = _labels_of(found, len(raw))
    _grow_along_axis(found, raw, raw_label, eps_raw, params.cluster_tolerance_m)
    found = _merge_similar(found, raw, eps_raw, params, on="raw")
    raw_label = _labels_of(found, len(raw))
    # absorbed until nothing changes: a fit absorbed late (a strip of a pipe's top joining its
    # cylinder) extends the bigger fit, and a strip beyond the old end now touches it
    for _ in range(_ABSORB_ROUNDS):
        new_label = _absorb(found, raw, raw_label, eps_raw, params)
        if np.array_equal(new_label, raw_label):
            break
        raw_label = new_label
    return found, raw_label


#: At most this many rounds of the last `_absorb` (a bound on its work; each round only moves
#: points from a fit into a bigger one).
_ABSORB_ROUNDS = 4


def _veil(f: _Found, raw, cams, max_incidence_deg: float) -> bool:
    """Is a plane fit a veil of flying pixels rather than a surface?

    Pixels on a depth edge that mix the two sides lie along the camera rays between them, so
    a plane through them contains those rays: its median incidence (ray vs normal) is near
    90°. No depth camera returns a real surface beyond about 85°; ``cams`` are the sensor
    positions (each point is taken as seen from the nearest).
    """
    if f.shape != "plane" or len(f.raw) == 0:
        return False
    q = raw[f.raw[:: max(1, len(f.raw) // 5000)]]
    ray = q - cams[cKDTree(cams).query(q)[1]]
    ray /= np.maximum(np.linalg.norm(ray, axis=1, keepdims=True), 1e-12)
    cos = np.abs(ray @ f.params["normal"])
    return bool(np.median(cos) < np.cos(np.deg2rad(max_incidence_deg)))


def _layers(f: _Found, raw, params: ExtractParams) -> list[_Found]:
    """A plane fit split at its step edges (`split_steps`: a door proud of its carcass), each
    layer refitted; any other fit as it is."""
    if f.shape != "plane" or len(f.raw) < 4 * params.tau_min:
        return [f]
    layer = split_steps(
        raw[f.raw], f.params["normal"], f.params["offset"], step_m=params.step_m,
        min_points=params.tau_min,
    )  # fmt: skip
    if layer.max() == 0:
        return [f]
    out = []
    for k in range(int(layer.max()) + 1):
        idx = f.raw[layer == k]
        fit = plane_fit.refine(raw[idx], np.zeros((len(idx), 3)), f.params)
        out.append(replace(f, params=fit, raw=idx, layer_group=id(f)))
    return out


def _stick_not_strip(f: _Found, raw, eps_raw, params: ExtractParams) -> None:
    """Turn a long, narrow, thick plane fit into the thin cylinder it is.

    Beyond about 2 m a post or rail of 2 cm radius is a band of points whose depth noise
    (1-2 cm) is as large as the radius: the coarse pass takes it for a plane strip and the thin
    pass never sees it (the points are taken). Its cross-section, seen along the band's long
    axis, is a compact blob: at most ``2 * thin_max_radius_m`` across (5-95 % spread) and at
    least a third as thick as it is wide (a strip of a real plane is thin across). Such a fit
    becomes a cylinder along the long axis, its radius started at half the mean spread and
    refitted by geometric least squares on the points (kept only when it stays in the thin
    range); its points are those the cylinder explains. Run after `_absorb`, so strips of a
    bigger surface (the rim of a wall) are already part of it.
    """
    q = raw[f.raw]
    if len(q) < 50:
        return
    fit = stick_cylinder(q, (params.radius_range_m[0], params.thin_max_radius_m))
    if fit is None:
        return
    f.shape, f.params = "cylinder", fit
    f.raw = f.raw[_distance_to(f, q) <= eps_raw[f.raw]]


def _grow_along_axis(
    found: list[_Found], raw, raw_label, eps_raw, gap_m: float, *, min_density: float = 0.2
) -> None:
    """Extend each cylinder along its axis over unassigned points on its surface.

    A rail seen at a growing range thins out into clusters too small for either pass, so it
    comes back as stubs with unassigned stretches between them. Points within the distance
    threshold of a cylinder's surface join it when a chain of such points, no two further apart
    along the axis than ``gap_m`` (and than three radii, at least 2 cm: flying pixels at a
    door edge line up with a handle), links them to the part already found, and the chain has
    at least ``min_density`` times the points per metre of the part (``raw_label`` is updated
    in place).
    """
    for i, f in enumerate(found):
        if f.shape != "cylinder" or len(f.raw) == 0:
            continue
        free = np.flatnonzero(raw_label < 0)
        if len(free) == 0:
            return
        near = free[_distance_to(f, raw[free]) <= eps_raw[free]]
        if len(near) == 0:
            continue
        axis, point = f.params["axis"], f.params["axis_point"]
        gap = min(gap_m, max(3.0 * f.params["radius"], 0.02))  # a 1 cm handle: 3 cm
        t_own = (raw[f.raw] - point) @ axis
        t = (raw[near] - point) @ axis
        order = np.argsort(t)
        t, near = t[order], near[order]
        run = np.r_[0, np.cumsum(np.diff(t) > gap)]
        runs = np.arange(run[-1] + 1)
        first = np.searchsorted(run, runs)
        last = np.searchsorted(run, runs, side="right") - 1
        touches = (t[first] <= t_own.max() + gap) & (t[last] >= t_own.min() - gap)
        # a run must be about as dense as the cylinder: a few strays on the surface behind a
        # chair leg line up with it too
        per_m = (last - first + 1) / np.maximum(t[last] - t[first], gap)
        touches &= per_m >= min_density * len(t_own) / max(float(np.ptp(t_own)), gap)
        take = near[touches[run]]
        raw_label[take] = i
        f.raw = np.concatenate([f.raw, take])


def _absorb(
    found: list[_Found], raw, raw_label, eps_raw, params: ExtractParams, *, explained: float = 0.8
) -> np.ndarray:
    """Give the points of a small fit to a bigger neighbouring one that explains them.

    A surface cut by an occlusion shadow, or whose rim points had normals bent by the edge of
    their neighbourhood, comes back as a second, small fit whose own parameters are poorly
    determined (a 7 cm strip along the top of a wall is fitted with a horizontal normal), so
    comparing parameters cannot join it; the bigger fit's model can. A fit is absorbed when a
    fit with at least twice its points, of any shape, has ``explained`` of its points within the
    distance threshold and touches it (closer than the clustering tolerance); a fit less than
    twice its size only when that one's own points are not explained by the smaller fit (half
    of them or more), except that of two cylinders (spheres) the one that explains the other's
    points better takes them. Its points that the bigger model explains join it; the rest
    become unassigned. Returns the new labels.
    """
    _set_raw(found, raw_label)
    rng = np.random.default_rng(0)
    sizes = np.array([len(f.raw) for f in found])
    trees: dict[int, cKDTree] = {}
    boxes: dict[int, tuple[np.ndarray, np.ndarray]] = {}
    out = raw_label.copy()
    for i in np.argsort(sizes, kind="stable"):
        own = found[i].raw
        if len(own) == 0:
            continue
        probe = _at_most(own, 2000, rng)
        probe_pts, probe_eps = raw[probe], eps_raw[probe]
        probe_box = _bounds(probe_pts)
        for j in np.argsort(-sizes, kind="stable").tolist():
            if sizes[j] < len(own):  # by decreasing size: no bigger fit follows
                break
            if j == i or _same_layer_group(found[i], found[j]):
                continue
            if j not in boxes:
                boxes[j] = _bounds_of(raw, found[j].raw)
            # no probe point is nearer fit j's points than their boxes are: farther apart than
            # the tolerance, the gap test below fails (the draw of `back` is kept, for the
            # random stream)
            far = _bounds_gap(probe_box, boxes[j]) > params.cluster_tolerance_m
            as_big = sizes[j] < 2 * len(own)
            if far and not as_big:
                continue
            near = _distance_to(found[j], probe_pts) <= probe_eps
            if near.mean() < explained:
                continue
            if as_big:  # about as big: absorb only what explains less
                back = _at_most(found[j].raw, 2000, rng)
                back_frac = float(np.mean(_distance_to(found[i], raw[back]) <= eps_raw[back]))
                # two cylinders (spheres) that each explain the other's points are one surface
                # (a chair leg as two stubs of one segment, one with a radius the leg's near
                # side cannot pin down): the one that explains the other better keeps both
                mutual = found[i].shape == found[j].shape != "plane"
                if far or (back_frac >= 0.5 and not (mutual and back_frac < near.mean())):
                    continue
            if j not in trees:
                theirs = found[j].raw
                step = max(1, len(theirs) // 50000)
                trees[j] = cKDTree(raw[theirs[::step]])
            gap = trees[j].query(probe_pts[near], k=1, distance_upper_bound=1.0)[0].min()
            if gap > params.cluster_tolerance_m:
                continue
            ok = _distance_to(found[j], raw[own]) <= eps_raw[own]
            out[own[ok]] = j
            out[own[~ok]] = -1
            found[j].raw = np.concatenate([found[j].raw, own[ok]])
            found[i].raw = np.zeros(0, dtype=np.intp)
            sizes[j] += int(ok.sum())
            sizes[i] = 0
            trees.pop(j, None)
            if j in boxes and ok.any():  # the box of the union: the same corners, exactly
                add = _bounds_of(raw, own[ok])
                boxes[j] = (np.minimum(boxes[j][0], add[0]), np.maximum(boxes[j][1], add[1]))
            break
    return out


# -- step edges ------------------------------------------------------------------------------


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
    comp = connected_components(m, src, dst).astype(np.int32)  # scipy.sparse.csgraph's labels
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


def _eroded_pieces(mask: np.ndarray) -> tuple[np.ndarray, int]:
    """The 4-connected pieces of ``mask`` eroded by a full 3×3 square (outside the grid empty),
    numbered 1.. in raster order of their first cell, 0 elsewhere: ``scipy.ndimage.label(
    scipy.ndimage.binary_erosion(mask, structure=np.ones((3, 3))))`` in numpy and the compiled
    union-find (`afford.geometry.components`), so that a frame with a step edge does not import
    scipy.ndimage (0.3-0.4 s of start-up)."""
    h, w = mask.shape
    pad = np.pad(mask, 1)
    eroded = np.logical_and.reduce([pad[i : i + h, j : j + w] for i in range(3) for j in range(3)])
    cells = np.flatnonzero(eroded)  # raster order
    pieces = np.zeros(mask.shape, dtype=np.int32)
    if len(cells) == 0:
        return pieces, 0
    index = np.full(h * w, -1, dtype=np.int64)
    index[cells] = np.arange(len(cells))
    right = cells[(cells % w < w - 1) & eroded.ravel()[np.minimum(cells + 1, h * w - 1)]]
    below = cells[cells + w < h * w]
    below = below[eroded.ravel()[below + w]]
    src = np.r_[index[right], index[below]]
    dst = np.r_[index[right + 1], index[below + w]]
    m = len(cells)
    comp = connected_components(m, src, dst).astype(np.int32)  # scipy.sparse.csgraph's labels
    n = int(comp.max()) + 1 if m else 0
    first = np.full(n, m, dtype=np.int64)  # number the pieces by their first cell
    np.minimum.at(first, comp, np.arange(m))
    rank = np.empty(n, dtype=np.int32)
    rank[np.argsort(first)] = np.arange(1, n + 1, dtype=np.int32)
    pieces.ravel()[cells] = rank[comp]
    return pieces, int(n)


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
        pieces, n = _eroded_pieces(grid == k)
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
