"""Step 1, samples: the points of each primitive thinned to one per cell, strays and strips of
other surfaces left out, model surfaces added; and what the later steps need about them
(`_World`: heights, shadows on the floor, contact tolerances, largest dimensions)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .._compiled import kernel
from .._types import unit
from ..neighbours import k_nearest, squeeze_empty_cells, tree_pays
from ..noise import NOISE_MODELS, nearest_sensor_distance
from ..primitives import Cylinder, Plane, Sphere
from ..voxel import column_min, voxel_keys
from .params import UNKNOWN_RANGE_M, AttachmentInputError, AttachmentParams
from .structure import _largest_dimension

_kernels = kernel("attachment._sample_kernels")


@dataclass(frozen=True, eq=False)
class _World:
    """Samples of all primitives (sorted by owner) and what the decision needs about them."""

    prims: list
    params: AttachmentParams
    samples: np.ndarray  # (S, 3)
    own: list  # per primitive, indices into samples
    tol: np.ndarray  # (S,) contact tolerance, m
    height: np.ndarray  # (S,) along up
    flat: np.ndarray  # (S, 2) the shadow on the floor
    bottom: np.ndarray  # (P,) 2 % height quantile
    single: np.ndarray  # (P,) fraction of one-point cells
    length: np.ndarray  # (P,) largest dimension (cylinder chains joined)
    support: np.ndarray  # (P,) upward-facing plane

    def ids(self, ks) -> str:
        return ", ".join(f"#{self.prims[k].id}" for k in sorted({int(k) for k in ks}))

    def of(self, members) -> np.ndarray:
        return np.concatenate([self.own[k] for k in members])


def _world(prims, pts, pos, up, camera_origins, params: AttachmentParams) -> _World:
    samples, owner, single = _samples(prims, pts, pos, params)
    starts = np.searchsorted(owner, np.arange(len(prims) + 1))
    own = [np.arange(starts[k], starts[k + 1]) for k in range(len(prims))]
    height = samples @ up
    e1 = unit(np.cross(up, [1.0, 0, 0] if abs(up[0]) < 0.9 else [0, 1.0, 0]))
    flat = np.stack([samples @ e1, samples @ np.cross(up, e1)], axis=1)
    cos_t = np.cos(np.deg2rad(params.support_tilt_deg))
    return _World(
        prims=prims,
        params=params,
        samples=samples,
        own=own,
        tol=_tolerance(samples, owner, prims, camera_origins, params),
        height=height,
        flat=flat,
        bottom=np.array([np.quantile(height[s], 0.02) if len(s) else np.inf for s in own]),
        single=single,
        length=_largest_dimension(prims, params),
        support=np.array(
            [isinstance(p, Plane) and float(np.dot(p.normal, up)) >= cos_t for p in prims], bool
        ),
    )


def _samples(prims, pts, pos, params: AttachmentParams):
    """Thinned points of every primitive plus its model surface (cylinders, spheres), sorted by
    owner: (S, 3) samples, (S,) owner position, and per primitive the fraction of its occupied
    cells that hold one point."""
    n = len(prims)
    out_p, out_o = [], []
    single = np.zeros(n)
    has_points = np.zeros(n, bool)
    if (pos >= 0).any():
        cells = _first_per_cell(pts, pos, params.sample_spacing_m)
        ko = cells.owner
        n_cells = np.bincount(ko, minlength=n)
        has_points = n_cells > 0
        single = np.bincount(ko[cells.count == 1], minlength=n) / np.maximum(n_cells, 1)
        dense = cells.count >= params.min_cell_points
        dense |= np.bincount(ko[dense], minlength=n)[ko] < 2 * params.min_part_samples
        first, ko = cells.first[dense], ko[dense]
        p = pts[first]
        on = np.flatnonzero(_on_own_surface(p, ko, prims, params))
        main = _main_parts(p, ko, on, params)
        out_p.append(p[on[main]])
        out_o.append(ko[on[main]])
    for k, prim in enumerate(prims):
        model = _model_samples(prim, params) if has_points[k] else None
        if model is not None:
            out_p.append(model)
            out_o.append(np.full(len(model), k, dtype=np.int64))
    if not out_p:
        return np.zeros((0, 3)), np.zeros(0, np.int64), single
    samples, owner = np.concatenate(out_p), np.concatenate(out_o)
    order = np.argsort(owner, kind="stable")
    return samples[order], owner[order], single


@dataclass(frozen=True, eq=False)
class _Cells:
    """The occupied (owner, cell) pairs of a grid, in (owner, cell) order."""

    first: np.ndarray  # (C,) index of one point of that owner in that cell
    count: np.ndarray  # (C,) points of that owner there
    owner: np.ndarray  # (C,) owner position
    key: np.ndarray  # (C,) int64 code of (owner, cell), increasing


def _first_per_cell(pts, pos, cell_m) -> _Cells:
    """The (owner, cell) pairs of the labelled points (``pos >= 0``) on a ``cell_m`` grid
    starting at their minimum corner. One padding cell per axis keeps the codes of face
    neighbours of occupied cells from aliasing another occupied cell."""
    labelled = pos >= 0
    used = np.flatnonzero(labelled)
    n_owner = int(pos.max()) + 1
    low, top = _labelled_box(pts, labelled)
    extent = (top - low) / cell_m
    if not (extent < 2.0**48).all():  # cells stay sharp to well below a cell (float64)
        raise AttachmentInputError(
            f"points: labelled points too far apart for a {cell_m} m sample grid "
            f"(spanning {(top - low).tolist()} m)"
        )
    d0, d1, d2 = (int(d) + 2 for d in extent)
    span = float(d0) * d1 * d2
    if span * n_owner < 2.0**62:
        code = pos.copy()  # -> ((pos * d0 + i) * d1 + j) * d2 + k
        step = 1 << 15  # in blocks that stay in cache, into reused buffers
        x, ijk = np.zeros(step), np.zeros(step, np.int64)
        with np.errstate(invalid="ignore"):  # unlabelled points may be NaN: dropped below
            for s in range(0, len(pts), step):
                n = min(step, len(pts) - s)
                for axis, dim in enumerate((d0, d1, d2)):
                    np.subtract(pts[s : s + n, axis], low[axis], out=x[:n])
                    np.divide(x[:n], cell_m, out=x[:n])
                    ijk[:n] = x[:n]  # >= 0 where labelled, so the cast floors
                    code[s : s + n] *= dim
                    code[s : s + n] += ijk[:n]
        code = code[used]
        # the default (unstable) argsort picks the point of each cell, as it always did here:
        # the lowest index (a cheaper sort) moves samples, and tip angles follow them
        at = np.argsort(code)
    else:  # far-flung points: close the gaps between occupied cells; sorted stably, as
        # the code before did for such grids
        code, (d0, d1, d2) = _gapless_code(pts[used], pos[used], low, cell_m)
        span = float(d0) * d1 * d2
        at = np.argsort(code, kind="stable")
    code = code[at]
    head = np.ones(len(code), bool)
    np.not_equal(code[1:], code[:-1], out=head[1:])
    starts = np.flatnonzero(head)
    key = code[starts]
    return _Cells(
        first=used[at[starts]],
        count=np.diff(np.append(starts, len(code))),
        owner=key // int(span),
        key=key,
    )


def _gapless_code(p, o, low, cell_m, pad=0):
    """(owner, cell) codes of points ``p`` (owners ``o``) spread too far for one code per cell
    of their box: along each axis, gaps between occupied cells shrink to ``max(pad, 1)`` empty
    cells, so the order of cells and which of them are neighbours up to that many cells apart
    are kept; ``pad`` padding cells below the first occupied, ``max(pad, 1)`` above the last.
    Also the dimensions."""
    gap = max(pad, 1)
    ijk = ((p - low) / cell_m).astype(np.int64)
    dims = squeeze_empty_cells(ijk, pad, gap)
    if float(dims[0]) * dims[1] * dims[2] * (int(o.max()) + 1) >= 2.0**62:
        raise AttachmentInputError(
            f"points: too many occupied {cell_m} m sample cells to number "
            f"({[d - 1 - gap - pad for d in dims]} along x, y, z)"
        )
    return ((o * dims[0] + ijk[:, 0]) * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2], dims


def _labelled_box(pts, labelled):
    """Smallest and largest coordinates (3,) of the labelled points, one column at a time
    (a reduction along the columns of an (N, 3) array is much slower)."""
    low = [pts[:, axis].min(where=labelled, initial=np.inf) for axis in range(3)]
    top = [pts[:, axis].max(where=labelled, initial=-np.inf) for axis in range(3)]
    return np.array(low), np.array(top)


def _on_own_surface(p, o, prims, params: AttachmentParams):
    """Mask leaving out plane samples that are another plane's points: a strip of wall points
    lies within the fit threshold of a horizontal plane through a pipe's top and would join the
    pipe to the wall. Dropped: a plane sample most of whose nearest samples belong to one other
    plane, lying on that plane (within 3 noise sigmas at 1.5 m, or the sample spacing), where
    the local surface (PCA of the neighbours) is that plane's and not its own. ``p`` is sorted
    by owner ``o``; neighbours by :func:`afford.geometry.neighbours.k_nearest`."""
    keep = np.ones(len(p), bool)
    k = params.normal_neighbours
    is_plane = np.array([isinstance(q, Plane) for q in prims], bool)
    check = np.flatnonzero(is_plane[o])
    if len(check) == 0 or len(p) <= k:
        return keep
    near = max(
        3.0 * float(NOISE_MODELS[params.sensor].sigma(UNKNOWN_RANGE_M)), params.sample_spacing_m
    )
    # only samples lying on another plane, inside its samples' box, can be that plane's points
    pad = near + 3 * params.sample_spacing_m  # its samples and their neighbours
    bounds = np.searchsorted(o, np.arange(len(prims) + 1))
    planes = np.flatnonzero(is_plane & (np.diff(bounds) > 0))
    q, oq = p[check], o[check]
    onto = np.zeros(len(check), np.uint8)
    box = np.array([[p[bounds[j] : bounds[j + 1], axis].min() for axis in range(3)]
                    + [p[bounds[j] : bounds[j + 1], axis].max() for axis in range(3)]
                    for j in planes]).reshape(-1, 6)  # fmt: skip
    group = max(1, (1 << 22) // len(check))  # planes per pass: (samples, planes) stays small
    for first in range(0, len(planes), group):
        some = slice(first, first + group)
        normals = np.array([prims[j].normal for j in planes[some]], dtype=np.float64)
        offsets = np.array([prims[j].offset for j in planes[some]], dtype=np.float64)
        _kernels.mark_on_other_plane(  # compiled: |q · n + offset| <= near, in the box
            np.ascontiguousarray(q @ normals.T), offsets, near, oq, planes[some].astype(np.int64),
            np.ascontiguousarray(box[some, :3] - pad), np.ascontiguousarray(box[some, 3:] + pad),
            q, onto,
        )  # fmt: skip
    onto = onto.view(bool)
    check = check[onto]
    if len(check) == 0:
        return keep
    nb = k_nearest(p[check], p, k, 2.0 * params.sample_spacing_m, tree=tree_pays(len(p)))
    mine = o[check]
    other = np.where(o[nb] != mine[:, None], o[nb], -1)
    j = other[np.arange(len(check)), np.argmax(other >= 0, axis=1)]
    share = (o[nb] == j[:, None]).mean(axis=1)
    cand = np.flatnonzero((j >= 0) & (share >= 0.5) & is_plane[np.maximum(j, 0)])
    if len(cand) == 0:
        return keep
    q = p[nb[cand]] - p[nb[cand]].mean(axis=1, keepdims=True)
    local = np.linalg.eigh(np.einsum("nki,nkj->nij", q, q))[1][:, :, 0]
    normal = np.array([q.normal if isinstance(q, Plane) else (0.0, 0.0, 0.0) for q in prims])
    offset = np.array([q.offset if isinstance(q, Plane) else 0.0 for q in prims])
    jj, mm = j[cand], mine[cand]
    dist = np.abs(np.einsum("ni,ni->n", p[check[cand]], normal[jj]) + offset[jj])
    cos_t = np.cos(np.deg2rad(params.surface_angle_deg))
    theirs = np.abs(np.einsum("ni,ni->n", local, normal[jj])) >= cos_t
    own = np.abs(np.einsum("ni,ni->n", local, normal[mm])) >= cos_t
    keep[check[cand[(dist <= near) & theirs & ~own]]] = False
    return keep


def _main_parts(p, o, on, params: AttachmentParams):
    """Mask over the samples ``p[on]`` keeping those in the main connected parts of their
    primitive: a few points on the primitive's surface far from its body (flying pixels near a
    wall) make false contacts.

    The parts are the Euclidean clusters of each primitive's samples (links up to
    ``part_link_m``, as :func:`afford.geometry.cluster.euclidean_clusters`), all primitives in
    one pass of the compiled union-find over a cell grid (`_owner_clusters`): the components
    the pairs of a KD-tree (or of the neighbour grid) give, without listing the pairs. Parts
    smaller than ``min_part_samples`` or ``min_part_fraction`` of the primitive's largest are
    left out (primitives with fewer than twice ``min_part_samples`` samples keep all)."""
    n = len(on)
    keep = np.ones(n, bool)
    if n == 0:
        return keep
    q, oq = p[on], o[on]
    n_prims = int(o.max()) + 1
    checked = np.bincount(oq, minlength=n_prims) >= 2 * params.min_part_samples
    if not checked.any():
        return keep
    comp = _owner_clusters(q, oq, n_prims, params.part_link_m)
    comp_owner = np.zeros(int(comp.max()) + 1, np.int64)
    comp_owner[comp] = oq
    sizes = np.bincount(comp)
    biggest = np.zeros(n_prims)
    np.maximum.at(biggest, comp_owner, sizes)
    limit = np.maximum(params.min_part_samples, params.min_part_fraction * biggest)
    keep[checked[oq] & (sizes < limit[comp_owner])[comp]] = False
    return keep


def _owner_clusters(q, oq, n_owner, r):
    """(n,) Euclidean cluster of each sample ``q`` among the samples of its own owner ``oq``
    (links up to ``r``): the compiled `afford.geometry._cluster_kernels.radius_components` on
    cells just under r/√3 coded ``owner · span + cell`` (each owner's cells a block of codes;
    two padding cells keep the neighbour offsets it compares, up to 2 cells, inside the
    block). Where the box holds too many cells to code, runs of empty cells shrink to 3
    (`_gapless_code`: cells 3 apart hold no pair within r)."""
    side = r / np.sqrt(3.0) * (1.0 - 1e-9)  # rounding of the cell index: stay below r/√3
    try:
        cell, dims = voxel_keys(q, side, pad=2)
        if float(np.prod(dims.astype(float))) * n_owner >= 2.0**62:
            raise ValueError("too many cells")
        code = oq * int(np.prod(dims)) + cell
    except ValueError:
        code, dims = _gapless_code(q, oq, column_min(q), side, pad=2)
    order = np.argsort(code, kind="stable").astype(np.intp)
    sk = code[order]
    head = np.ones(len(sk), bool)
    np.not_equal(sk[1:], sk[:-1], out=head[1:])
    starts = np.append(np.flatnonzero(head), len(sk)).astype(np.intp)
    comp = np.empty(len(q), np.intp)
    kernel("_cluster_kernels").radius_components(
        np.ascontiguousarray(q, dtype=np.float64), order, sk[head], starts,
        np.array([dims[0] * n_owner, dims[1], dims[2]], dtype=np.int64), side, float(r),
        np.empty(len(q), np.intp), comp,
    )  # fmt: skip
    return comp


def _model_samples(prim, params: AttachmentParams):
    """Surface samples of a cylinder (over its inlier length) or a sphere: the unseen bottom of
    a ball or underside of a pipe touch their supports. None for planes and for structure."""
    step = params.sample_spacing_m
    if isinstance(prim, Sphere):
        r = prim.radius
        if 2 * r >= params.structure_extent_m:
            return None
        n = int(np.clip(4 * np.pi * r**2 / step**2, 12, 4000))  # Fibonacci sphere
        t = np.arange(n) + 0.5
        z = 1 - 2 * t / n
        phi = np.pi * (1 + 5**0.5) * t
        s = np.sqrt(1 - z**2)
        return np.asarray(prim.center) + r * np.stack([s * np.cos(phi), s * np.sin(phi), z], 1)
    if isinstance(prim, Cylinder):
        r, length = prim.radius, prim.length
        if max(2 * r, length) >= params.structure_extent_m:
            return None
        a = unit(prim.axis, name="axis")
        b = unit(np.cross(a, [1.0, 0, 0] if abs(a[0]) < 0.9 else [0, 1.0, 0]))
        c = np.cross(a, b)
        ang = np.linspace(0, 2 * np.pi, int(np.clip(2 * np.pi * r / step, 8, 64)), endpoint=False)
        t = np.linspace(-length / 2, length / 2, int(np.clip(length / step, 2, 200)) + 1)
        ring = r * (np.cos(ang)[:, None] * b + np.sin(ang)[:, None] * c)
        return (np.asarray(prim.center) + t[:, None, None] * a + ring[None]).reshape(-1, 3)
    return None


def _tolerance(samples, owner, prims, camera_origins, params: AttachmentParams):
    """Contact tolerance per sample, m: the gap plus ``contact_sigmas`` noise sigmas."""
    if camera_origins is not None:
        cams = np.asarray(camera_origins, dtype=np.float64)
        if cams.ndim != 2 or cams.shape[1] != 3 or len(cams) == 0 or not np.isfinite(cams).all():
            raise AttachmentInputError(
                f"camera_origins: expected finite (F, 3) positions, F >= 1, got shape {cams.shape}"
            )
        z = nearest_sensor_distance(samples, cams)
    else:
        dist = np.array([p.camera_distance for p in prims], dtype=np.float64)
        dist = np.where(np.isfinite(dist) & (dist > 0), dist, UNKNOWN_RANGE_M)
        z = dist[owner]
    return params.contact_gap_m + params.contact_sigmas * NOISE_MODELS[params.sensor].sigma(z)
