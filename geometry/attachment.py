"""Free-standing or attached: can a primitive be pushed or lifted as a whole?

Table I's Push and Lift apply only to objects that can move as a whole (``free_standing``). A
single primitive does not say so; its contacts do. This module decides it from the labelled
points of the primitives (the output of :func:`afford.geometry.decompose.extract_primitives`):

1. **Samples.** The points of each primitive are thinned to one per ``sample_spacing_m`` cell.
   Flying pixels (one per cell), stray clusters far from the primitive's body and strips of
   another plane that lie within a plane's fit threshold are left out; cylinders and spheres
   add samples of their model surface, so the unseen bottom of a ball touches the floor.
2. **Structure.** A primitive whose largest dimension reaches ``structure_extent_m`` (floor,
   walls, a tunnel, a long pipe or rail, coaxial fragments of one cylinder counted together),
   a horizontal plane at floor height and a plane coplanar with a structural plane it touches
   are building structure: attached.
3. **Contacts.** Two primitives touch where their samples are closer than
   ``contact_gap_m + contact_sigmas * sigma(range)`` (the depth noise at each sample's range;
   the gap covers brackets, hinges and frames the sensor does not resolve). A contact where the
   upper primitive touches with its bottom an upward-facing plane is a *rest* (standing on a
   support); any other contact is rigid.
4. **Bodies.** Primitives joined by rigid contacts form one body (the faces of a box; a chair's
   seat, legs and back; a pipe with its posts); a thin post standing under a body, inside its
   shadow, is one of its legs even when the joint is hidden. Bodies are decided bottom-up:

   - a rigid contact with structure (touching a wall, hanging from a ceiling, a door flush in
     a carcass, via any member) makes the body attached;
   - a body larger than ``structure_extent_m`` is attached (too large to move as a whole);
   - a body resting on supports is free when it stands stably: its centre of mass (mean of
     its surface samples) must tilt by at least ``min_tip_deg`` before it passes the edge of
     the support polygon (hull of the contact samples). A body that cannot stand on its own (a
     post; a pipe on two posts as one body) is fixed where it touches attached supports: those
     members are attached and the rest is decided again (the pipe then lies stably on the
     fixed posts: free). An unstable body resting on a free body belongs to it: free;
   - members rigidly touching a fixed (attached, non-structure) primitive are fixed too;
   - a body touching nothing is held by something unseen: attached (``floating_attached``).

   A primitive made mostly of one-point cells (fitted to flying pixels) joins no body and takes
   the verdict of the primitive it touches most.

Notes
-----
Kaiser et al. (Humanoids 2015) validate Push and Lift on objects the robot can move; the paper
does not say how ``free_standing`` is perceived. These rules are ours and use geometry only:
a box pushed against a wall counts as attached, a chair whose legs were all missed floats and
counts as attached, a pipe of which only one support post was seen cannot lie on it and counts
as attached.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from afford.errors import AffordError
from scipy.sparse import coo_matrix
from scipy.sparse.csgraph import connected_components
from scipy.spatial import ConvexHull, QhullError, cKDTree

from ._types import unit
from .noise import NOISE_MODELS, nearest_sensor_distance
from .primitives import Cylinder, Plane, Sphere
from .voxel import column_max, column_min

Primitive = Plane | Cylinder | Sphere

#: Range (m) assumed for the noise of a primitive whose camera distance is unknown (NaN).
UNKNOWN_RANGE_M = 1.5

_UNDECIDED, _ATTACHED, _FREE = 0, 1, 2


class AttachmentInputError(AffordError):
    """Bad input to :func:`attachment` (names the argument and what is wrong with it)."""


@dataclass(frozen=True)
class AttachmentParams:
    """Tolerances of the attachment decision (metres; degrees where named ``_deg``).

    Attributes
    ----------
    contact_gap_m : float, >= 0
        Gap bridged by a contact besides the sensor noise, m: mounting brackets, hinges and
        frames are not seen (a handle 2 cm before its door, a rail 4 cm from its wall, a chair
        back 5 cm above its seat).
    contact_sigmas : float, >= 0
        Contact tolerance in standard deviations of the depth noise at each sample's range.
    sensor : str
        Noise model, a key of ``afford.geometry.noise.NOISE_MODELS``.
    sample_spacing_m : float, > 0
        The points of each primitive are thinned to one per cell of this size, m.
    structure_extent_m : float, > 0
        A primitive or body whose largest dimension reaches this is structure, m (longer than
        the robot is tall: it cannot move it as a whole).
    support_tilt_deg : float
        A plane whose normal is within this angle of up can carry what rests on it.
    coplanar_deg : float
        A plane touching a structural plane, parallel to it within this angle and lying in it
        (within twice the contact tolerance) is part of that structure.
    chain_angle_deg, chain_gap_m, strip_width_m : float
        Cylinders with axes parallel within ``chain_angle_deg``, on one line, of similar radius
        and with gaps below ``chain_gap_m`` (m) along it are fragments of one cylinder: their
        joint length is compared with ``structure_extent_m``. Plane strips (no wider than
        ``strip_width_m``, three times as long) on a cylinder's line count too.
    min_tip_deg : float
        Smallest tipping angle of a body that stands stably, degrees.
    leg_width_m : float
        A body no wider than this (m), standing on the level of another body, inside its shadow
        and below its top, is one of its legs.
    end_overhang_m : float
        A cylinder resting on two or more supports that overhangs neither outer one by more
        than this (m) ends on them: mounted between them (a rail on posts), attached.
    min_contact_points : int, >= 1
        Samples (both sides together) needed for a contact.
    min_cell_points : int, >= 1
        Cells holding fewer points of a primitive give no sample (flying pixels between a depth
        edge and the background lie about one per cell); ignored for a primitive that would
        keep fewer than ``2 * min_part_samples`` samples.
    sparse_fraction : float, > 0
        A primitive with at least this fraction of one-point cells is fitted to flying pixels
        (above 1: none is).
    normal_neighbours : int, >= 3
        Neighbours of the local-surface test (see ``surface_angle_deg``).
    surface_angle_deg : float
        A plane sample is left out where most of its ``normal_neighbours`` nearest samples
        belong to another plane that it lies on, and the local surface (their PCA) is within
        this angle of that plane and not of its own (a strip of a wall within the fit
        threshold of a horizontal plane).
    part_link_m, min_part_samples, min_part_fraction :
        The samples of a primitive are split into Euclidean clusters (links up to
        ``part_link_m``, m); clusters smaller than ``min_part_samples`` or than
        ``min_part_fraction`` of the largest are stray points and are left out.
    floating_attached : bool
        Whether a body touching nothing counts as attached (held by something unseen).
    """

    contact_gap_m: float = 0.06
    contact_sigmas: float = 3.0
    sensor: str = "kinect"
    sample_spacing_m: float = 0.02
    structure_extent_m: float = 1.8
    support_tilt_deg: float = 30.0
    coplanar_deg: float = 10.0
    chain_angle_deg: float = 10.0
    chain_gap_m: float = 1.0
    strip_width_m: float = 0.2
    min_tip_deg: float = 5.0
    leg_width_m: float = 0.1
    end_overhang_m: float = 0.08
    min_contact_points: int = 3
    min_cell_points: int = 2
    sparse_fraction: float = 0.7
    normal_neighbours: int = 12
    surface_angle_deg: float = 30.0
    part_link_m: float = 0.06
    min_part_samples: int = 10
    min_part_fraction: float = 0.2
    floating_attached: bool = True

    def __post_init__(self) -> None:
        checks = {
            "contact_gap_m": self.contact_gap_m >= 0,
            "contact_sigmas": self.contact_sigmas >= 0,
            "chain_gap_m": self.chain_gap_m >= 0,
            "sample_spacing_m": self.sample_spacing_m > 0,
            "structure_extent_m": self.structure_extent_m > 0,
            "part_link_m": self.part_link_m > 0,
            "sparse_fraction": self.sparse_fraction > 0,
            "min_contact_points": self.min_contact_points >= 1,
            "min_cell_points": self.min_cell_points >= 1,
            "normal_neighbours": self.normal_neighbours >= 3,
        }
        for name, ok in checks.items():
            if not ok:
                raise AttachmentInputError(f"params.{name}: out of range ({getattr(self, name)})")
        if self.sensor not in NOISE_MODELS:
            raise AttachmentInputError(
                f"params.sensor: unknown sensor {self.sensor!r}; known: {', '.join(NOISE_MODELS)}"
            )


@dataclass(frozen=True, eq=False)
class Attachment:
    """Result of :func:`attachment`, one entry per primitive in input order.

    Attributes
    ----------
    free : (P,) bool
        True where the primitive can be moved as a whole (``free_standing``).
    body : (P,) int
        Body (primitives decided together) of each primitive.
    reason : tuple of str
        Why, in words, naming primitives by id (``"structure: largest dimension 3.81 m"``,
        ``"stands on #0 (tips at 36 deg)"``).
    contacts : (K, 2) int
        Touching pairs of primitive positions (i < j).
    """

    free: npt.NDArray[np.bool_]
    body: npt.NDArray[np.intp]
    reason: tuple[str, ...]
    contacts: npt.NDArray[np.intp]


def free_standing(
    primitives: Sequence[Primitive],
    points: npt.ArrayLike,
    labels: npt.ArrayLike,
    up: npt.ArrayLike,
    *,
    floor_height_m: float | None = None,
    camera_origins: npt.ArrayLike | None = None,
    params: AttachmentParams | None = None,
) -> npt.NDArray[np.bool_]:
    """Whether each primitive can be pushed or lifted as a whole: ``attachment(...).free``.

    Parameters and errors as for :func:`attachment`.

    Examples
    --------
    >>> from afford.geometry.decompose import extract_primitives
    >>> ex = extract_primitives(scene)  # doctest: +SKIP
    >>> free = free_standing(ex.primitives, scene.points, ex.labels, scene.up)  # doctest: +SKIP
    """
    return attachment(
        primitives,
        points,
        labels,
        up,
        floor_height_m=floor_height_m,
        camera_origins=camera_origins,
        params=params,
    ).free


def attachment(
    primitives: Sequence[Primitive],
    points: npt.ArrayLike,
    labels: npt.ArrayLike,
    up: npt.ArrayLike,
    *,
    floor_height_m: float | None = None,
    camera_origins: npt.ArrayLike | None = None,
    params: AttachmentParams | None = None,
) -> Attachment:
    """Decide from contacts which primitives are free-standing and which are attached.

    Parameters
    ----------
    primitives : sequence of Plane, Cylinder or Sphere
        The primitives, with distinct ``id``; ``labels`` refers to these ids.
    points : (N, 3) float64
        The cloud the primitives were extracted from, metres, world frame. Points labelled -1
        may be NaN (invalid input points); labelled points must be finite.
    labels : (N,) int
        Primitive id of each point, -1 for none (``Extraction.labels``).
    up : (3,) float
        Up direction (opposite to gravity), any length.
    floor_height_m : float, optional
        Height of the floor along ``up``, m. By default it is taken from the primitives'
        ``height`` field (height of their centroid or centre above the floor).
    camera_origins : (F, 3) float, optional
        Sensor positions, m: the noise of each sample is taken at its range from the nearest.
        By default each primitive's ``camera_distance`` is used (1.5 m where it is NaN).
    params : AttachmentParams, optional
        Tolerances; the defaults suit depth cameras at 0.4-4 m.

    Returns
    -------
    Attachment
        ``free`` per primitive, the bodies, a reason per primitive and the contacts.

    Raises
    ------
    AttachmentInputError
        For arrays of the wrong shape, non-finite labelled points, labels naming no primitive,
        duplicate ids, a zero ``up`` or bad ``camera_origins``.
    """
    params = params or AttachmentParams()
    prims = list(primitives)
    up_v = _check_up(up)
    pts, pos = _check_points_labels(points, labels, prims)
    if not prims:
        empty = np.zeros(0, dtype=np.intp)
        return Attachment(np.zeros(0, bool), empty, (), np.zeros((0, 2), np.intp))
    floor_h = _floor_height(prims, up_v) if floor_height_m is None else float(floor_height_m)
    if not np.isfinite(floor_h):
        raise AttachmentInputError(f"floor_height_m: not finite ({floor_height_m})")
    w = _world(prims, pts, pos, up_v, camera_origins, params)
    return _Decision(w, floor_h).run()


# ------------------------------------------------------------------------------------------
# input


def _check_up(up: npt.ArrayLike) -> np.ndarray:
    arr = np.asarray(up, dtype=np.float64)
    if arr.shape != (3,):
        raise AttachmentInputError(f"up: expected 3 values, got shape {arr.shape}")
    try:
        return unit(arr, name="up")
    except ValueError as exc:
        raise AttachmentInputError(str(exc)) from None


def _check_points_labels(points, labels, prims):
    """The points as float64 and the position (0..P-1) of each point's primitive, or -1."""
    try:
        pts = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise AttachmentInputError(f"points: not numeric ({exc})") from None
    if pts.ndim != 2 or pts.shape[1] != 3:
        raise AttachmentInputError(f"points: expected an (N, 3) array, got shape {pts.shape}")
    lab = np.asarray(labels)
    if lab.shape != (len(pts),):
        raise AttachmentInputError(
            f"labels: expected one label per point ({len(pts)}), got shape {lab.shape}"
        )
    if lab.size and not np.issubdtype(lab.dtype, np.integer):
        raise AttachmentInputError(f"labels: expected integers, got dtype {lab.dtype}")
    ids = np.array([p.id for p in prims], dtype=np.int64)
    if len(np.unique(ids)) != len(ids):
        raise AttachmentInputError("primitives: ids are not distinct")
    pos = _positions(lab, ids)
    unknown = pos == -2
    if unknown.any():
        raise AttachmentInputError(
            f"labels: {int(unknown.sum())} points carry the id of no primitive "
            f"(e.g. {int(lab[unknown][0])})"
        )
    if not np.isfinite(pts.sum()):  # NaN is allowed where nothing is labelled
        bad = ~np.isfinite(pts).all(axis=1) & (pos >= 0)
        if bad.any():
            raise AttachmentInputError(f"points: {int(bad.sum())} labelled points are not finite")
    return pts, pos


def _positions(lab, ids):
    """Position (0..P-1) in ``ids`` of each label; -1 for negative labels, -2 for unknown ones.
    One table lookup when the ids are small non-negative integers, else a sorted search."""
    pos = np.full(lab.shape, -1, dtype=np.int64)
    if lab.size == 0:
        return pos
    top = int(ids.max(initial=-1))
    if len(ids) and int(ids.min()) >= 0 and top <= 4 * lab.size + 1024:
        table = np.full(top + 2, -2, dtype=np.int64)  # label -> position; table[-1]: -1
        table[-1] = -1
        table[ids] = np.arange(len(ids))
        if int(lab.min()) < -1 or int(lab.max()) > top:
            pos = table[np.clip(lab.astype(np.int64), -1, top)]  # below -1: unlabelled
            pos[lab > top] = -2
            return pos
        return table[lab]
    used = lab >= 0
    if not len(ids):
        pos[used] = -2
        return pos
    order = np.argsort(ids)
    at = np.minimum(np.searchsorted(ids[order], lab[used]), len(ids) - 1)
    pos[used] = np.where(ids[order][at] == lab[used], order[at], -2)
    return pos


def _floor_height(prims, up) -> float:
    """Floor height along ``up`` from the primitives' own ``height`` fields."""
    h = [
        float(np.asarray(p.centroid if isinstance(p, Plane) else p.center) @ up) - p.height
        for p in prims
    ]
    return float(np.median(h))


# ------------------------------------------------------------------------------------------
# samples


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
        first, key, ko = cells.first[dense], cells.key[dense], ko[dense]
        p = pts[first]
        tree = functools.cache(lambda: _tree(p))  # shared by the two filters
        on = np.flatnonzero(_on_own_surface(p, ko, prims, params, tree))
        main = _main_parts(p, ko, key[on], on, cells.steps, params, tree)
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
    steps: np.ndarray  # (3,) code differences to the next cell along z, y and x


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
        steps=np.array([1, d2, d1 * d2], dtype=np.int64),
    )


def _gapless_code(p, o, low, cell_m):
    """(owner, cell) codes of points ``p`` (owners ``o``) spread too far for one code per cell
    of their box: along each axis, gaps between occupied cells shrink to one empty cell, so
    the order of cells and which of them are face neighbours are kept. Also the dimensions."""
    ijk = ((p - low) / cell_m).astype(np.int64)
    dims = []
    for axis in range(3):
        occupied, inverse = np.unique(ijk[:, axis], return_inverse=True)
        ijk[:, axis] = np.cumsum(np.minimum(np.diff(occupied, prepend=occupied[0]), 2))[inverse]
        dims.append(int(ijk[:, axis].max()) + 2)
    if float(dims[0]) * dims[1] * dims[2] * (int(o.max()) + 1) >= 2.0**62:
        raise AttachmentInputError(
            f"points: too many occupied {cell_m} m sample cells to number "
            f"({[d - 2 for d in dims]} along x, y, z)"
        )
    return ((o * dims[0] + ijk[:, 0]) * dims[1] + ijk[:, 1]) * dims[2] + ijk[:, 2], dims


def _labelled_box(pts, labelled):
    """Smallest and largest coordinates (3,) of the labelled points, one column at a time
    (a reduction along the columns of an (N, 3) array is much slower)."""
    low = [pts[:, axis].min(where=labelled, initial=np.inf) for axis in range(3)]
    top = [pts[:, axis].max(where=labelled, initial=-np.inf) for axis in range(3)]
    return np.array(low), np.array(top)


def _on_own_surface(p, o, prims, params: AttachmentParams, tree):
    """Mask leaving out plane samples that are another plane's points: a strip of wall points
    lies within the fit threshold of a horizontal plane through a pipe's top and would join the
    pipe to the wall. Dropped: a plane sample most of whose nearest samples belong to one other
    plane, lying on that plane (within 3 noise sigmas at 1.5 m, or the sample spacing), where
    the local surface (PCA of the neighbours) is that plane's and not its own. ``p`` is sorted
    by owner ``o``; ``tree()`` is a KD-tree of ``p``."""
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
    onto = np.zeros(len(check), bool)
    group = max(1, (1 << 22) // len(check))  # planes per pass: (samples, planes) stays small
    for first in range(0, len(planes), group):
        some = planes[first : first + group]
        normals = np.array([prims[j].normal for j in some], dtype=np.float64)
        offsets = np.array([prims[j].offset for j in some], dtype=np.float64)
        on_plane = np.abs(q @ normals.T + offsets) <= near  # (samples, planes)
        on_plane &= oq[:, None] != some[None]
        for col, j in enumerate(some):
            idx = np.flatnonzero(on_plane[:, col] & ~onto)
            mine = p[bounds[j] : bounds[j + 1]]
            inside = np.ones(len(idx), bool)
            for axis in range(3):
                lo, hi = mine[:, axis].min() - pad, mine[:, axis].max() + pad
                inside &= (q[idx, axis] >= lo) & (q[idx, axis] <= hi)
            onto[idx[inside]] = True
    check = check[onto]
    if len(check) == 0:
        return keep
    _, nb = tree().query(p[check], k=k, workers=-1)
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


def _main_parts(p, o, key, on, steps, params: AttachmentParams, tree):
    """Mask over the samples ``p[on]`` keeping those in the main connected parts of their
    primitive: a few points on the primitive's surface far from its body (flying pixels near a
    wall) make false contacts.

    The parts are the Euclidean clusters of each primitive's samples (links up to
    ``part_link_m``, as :func:`afford.geometry.cluster.euclidean_clusters`), found without
    listing every link: samples in face-neighbouring cells (codes ``key`` + ``steps``; ``key``
    increasing) are linked where they are close enough (always, for links longer than the
    cells' farthest corners), then only the samples outside the largest part so found look
    for their other links (``tree()``, a KD-tree of ``p``). A link missed that way joins two
    samples of one part already."""
    n = len(on)
    keep = np.ones(n, bool)
    if n == 0:
        return keep
    q, oq = p[on], o[on]
    n_prims = int(o.max()) + 1
    checked = np.bincount(oq, minlength=n_prims) >= 2 * params.min_part_samples
    if not checked.any():
        return keep
    link_m = params.part_link_m
    sure = link_m > 6**0.5 * params.sample_spacing_m * (1 + 1e-6)
    rows, cols = [], []
    for step in steps:
        want = key + step
        j = np.minimum(np.searchsorted(key, want), n - 1)
        i = np.flatnonzero(key[j] == want)
        j = j[i]
        if not sure:
            d = q[i] - q[j]
            close = np.einsum("ij,ij->i", d, d) <= link_m**2 * (1 - 1e-9)  # surely a link
            i, j = i[close], j[close]
        rows.append(i)
        cols.append(j)
    comp = _components(n, rows, cols)
    comp_owner = np.zeros(int(comp.max()) + 1, np.int64)
    comp_owner[comp] = oq
    by_size = np.lexsort((np.bincount(comp), comp_owner))
    last = np.ones(len(by_size), bool)
    last[:-1] = comp_owner[by_size[1:]] != comp_owner[by_size[:-1]]
    largest = np.zeros(len(by_size), bool)
    largest[by_size[last]] = True  # one per primitive
    rest = np.flatnonzero(checked[oq] & ~largest[comp])
    if len(rest):
        where = np.full(len(p), -1, np.int64)
        where[on] = np.arange(n)
        hits = _tree(q[rest]).sparse_distance_matrix(tree(), link_m, output_type="ndarray")
        a, found = rest[hits["i"]], hits["j"]  # all pairs within link_m, as query_pairs
        b = where[found]
        ok = (b >= 0) & (o[found] == oq[a])
        comp = _components(len(comp_owner), [comp[a[ok]]], [comp[b[ok]]])[comp]
        comp_owner = np.zeros(int(comp.max()) + 1, np.int64)
        comp_owner[comp] = oq
    sizes = np.bincount(comp)
    biggest = np.zeros(n_prims)
    np.maximum.at(biggest, comp_owner, sizes)
    limit = np.maximum(params.min_part_samples, params.min_part_fraction * biggest)
    keep[checked[oq] & (sizes < limit[comp_owner])[comp]] = False
    return keep


def _components(n, rows, cols):
    """Connected components (labels 0..) of the graph on ``n`` nodes with the given links."""
    r = np.concatenate(rows) if rows else np.zeros(0, np.intp)
    c = np.concatenate(cols) if cols else np.zeros(0, np.intp)
    graph = coo_matrix((np.ones(len(r), np.int8), (r, c)), shape=(n, n))
    return connected_components(graph, directed=False)[1]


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


def _largest_dimension(prims, params: AttachmentParams):
    """Largest dimension of each primitive, m. Cylinders count with their coaxial fragments
    (cylinders, and narrow plane strips on a cylinder's line, with gaps below ``chain_gap_m``):
    a rail seen in pieces between occluders is as long as all of them."""
    out = np.zeros(len(prims))
    lines = []  # (position, axis, centre, half-width, length, is_cylinder)
    for k, p in enumerate(prims):
        if isinstance(p, Plane):
            out[k] = max(p.extent)
            major, minor = p.extent
            if minor <= params.strip_width_m and major >= 3 * minor:
                lines.append(
                    (k, np.asarray(p.axes[0]), np.asarray(p.centroid), minor / 2, major, 0)
                )
        elif isinstance(p, Sphere):
            out[k] = 2 * p.radius
        else:
            out[k] = max(2 * p.radius, p.length)
            lines.append((k, np.asarray(p.axis), np.asarray(p.center), p.radius, p.length, 1))
    cos_a = np.cos(np.deg2rad(params.chain_angle_deg))
    rows, cols = [], []
    for n, (a, ax, ca, ra, la, cyl_a) in enumerate(lines):
        for b, bx, cb, rb, lb, cyl_b in lines[n + 1 :]:
            if not (cyl_a or cyl_b) or abs(float(ax @ bx)) < cos_a:
                continue
            if cyl_a and cyl_b and abs(ra - rb) > max(0.5 * min(ra, rb), 0.01):
                continue
            d = cb - ca
            off = float(np.linalg.norm(d - (d @ ax) * ax))
            gap = abs(float(d @ ax)) - 0.5 * (la + lb)
            if off <= max(ra, rb) + params.contact_gap_m and gap <= params.chain_gap_m:
                rows.append(a)
                cols.append(b)
    if not rows:
        return out
    graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(len(prims), len(prims)))
    comp = connected_components(graph, directed=False)[1]
    by_pos = {line[0]: line for line in lines}
    for c in np.unique(comp[rows]):
        members = [k for k in by_pos if comp[k] == c]
        ax = next(by_pos[k][1] for k in members if by_pos[k][5])
        ends = [float(by_pos[k][2] @ ax) + s * by_pos[k][4] / 2 for k in members for s in (-1, 1)]
        out[members] = np.maximum(out[members], max(ends) - min(ends))
    return out


# ------------------------------------------------------------------------------------------
# contacts


@dataclass(eq=False)
class _Contact:
    i: int
    j: int
    si: np.ndarray  # samples of i within tolerance of j
    sj: np.ndarray  # samples of j within tolerance of i
    rest_ij: bool  # i stands on j (by position)
    rest_ji: bool

    def sides(self):
        """``(member, other, member's contact samples, other's, member rests on other)``, both
        ways round."""
        return (
            (self.i, self.j, self.si, self.sj, self.rest_ij),
            (self.j, self.i, self.sj, self.si, self.rest_ji),
        )


def _contacts(w: _World) -> list[_Contact]:
    """Touching pairs: samples of each side within their tolerance of the other's samples.

    Only the samples of each side inside the other's box (grown by the largest tolerance) can
    touch it, so each pair is decided on those alone: the two KD-trees are built on them. The
    samples of a large primitive are sorted along x once; a box then takes a run of them."""
    s, own, tol = w.samples, w.own, w.tol
    present = [k for k in range(len(own)) if len(own[k])]
    if len(present) < 2:
        return []
    reach = float(tol.max())
    part = [s[own[k][0] : own[k][-1] + 1] for k in present]  # own[k]: a run of samples
    lo = np.array([column_min(q) for q in part]) - reach
    hi = np.array([column_max(q) for q in part]) + reach
    near = np.all((lo[:, None] <= hi[None]) & (lo[None] <= hi[:, None]), axis=2)
    by_x = {}

    def inside(k: int, b: int) -> np.ndarray:
        """Samples of primitive ``k`` (increasing) inside the box of ``present[b]``."""
        idx = own[k]
        if len(idx) > 4096:  # a run sorted along x picks the box's slab without a full pass
            if k not in by_x:
                order = np.argsort(s[idx, 0], kind="stable")
                by_x[k] = (idx[order], s[idx[order], 0])
            idx, x = by_x[k]
            idx = idx[np.searchsorted(x, lo[b, 0]) : np.searchsorted(x, hi[b, 0], side="right")]
        q = s[idx]
        box = (q[:, 0] >= lo[b, 0]) & (q[:, 0] <= hi[b, 0])
        for c in (1, 2):
            box &= (q[:, c] >= lo[b, c]) & (q[:, c] <= hi[b, c])
        return np.sort(idx[box])

    out = []
    for a, b in zip(*np.nonzero(np.triu(near, 1)), strict=True):
        i, j = present[a], present[b]
        si, sj = inside(i, b), inside(j, a)
        if len(si) == 0 or len(sj) == 0:
            continue
        # a sample of j within `reach` of one of `si` lies in i's grown box: among `sj`
        pi, pj = s[si], s[sj]
        ci = si[_tree(pj).query(pi, distance_upper_bound=reach)[0] <= tol[si]]
        cj = sj[_tree(pi).query(pj, distance_upper_bound=reach)[0] <= tol[sj]]
        if len(ci) and len(cj) and len(ci) + len(cj) >= w.params.min_contact_points:
            out.append(
                _Contact(
                    i, j, ci, cj, _rests(w, ci, cj, w.bottom[i]), _rests(w, cj, ci, w.bottom[j])
                )
            )
    return out


def _rests(w: _World, si, sj, bottom_i) -> bool:
    """Whether a contact is at the bottom of the first primitive and over the second."""
    hi, hj = np.median(w.height[si]), np.median(w.height[sj])
    return bool(hi <= bottom_i + float(np.median(w.tol[si])) and hj <= hi)


def _coplanar(w: _World, a: int, b: int, c: _Contact) -> bool:
    """Whether plane ``a`` lies in plane ``b`` (parallel, within twice the contact tolerance)."""
    pa, pb = w.prims[a], w.prims[b]
    if not (isinstance(pa, Plane) and isinstance(pb, Plane)):
        return False
    if abs(float(np.dot(pa.normal, pb.normal))) < np.cos(np.deg2rad(w.params.coplanar_deg)):
        return False
    tol = float(np.median(w.tol[np.concatenate([c.si, c.sj])]))
    return abs(float(np.dot(pb.normal, pa.centroid)) + pb.offset) <= 2 * tol


# ------------------------------------------------------------------------------------------
# decisions


class _Decision:
    """The bottom-up decision over bodies (module docstring, step 4); ``run()`` once."""

    def __init__(self, w: _World, floor_h: float) -> None:
        n = len(w.prims)
        self.w = w
        self.state = np.zeros(n, dtype=np.int8)
        self.reason = [""] * n
        self.body = np.full(n, -1, dtype=np.intp)
        self.n_body = 0
        self.all_contacts = _contacts(w)
        # primitives fitted to flying pixels join nothing (a "plane" bridging a pipe and the
        # wall behind it); they follow what they touch most, at the end
        self.sparse = (w.single >= w.params.sparse_fraction) & (
            w.length < w.params.structure_extent_m
        )
        self.contacts = [c for c in self.all_contacts if not (self.sparse[c.i] or self.sparse[c.j])]
        self.structure = self._structure(floor_h)

    def _structure(self, floor_h: float) -> np.ndarray:
        w, params = self.w, self.w.params
        structure = np.zeros(len(w.prims), bool)
        for k in range(len(w.prims)):
            if w.length[k] >= params.structure_extent_m:
                structure[k] = True
                self.reason[k] = f"structure: largest dimension {w.length[k]:.2f} m"
            elif w.support[k] and len(w.own[k]):
                h = float(np.median(w.height[w.own[k]]))
                if abs(h - floor_h) <= float(np.median(w.tol[w.own[k]])):
                    structure[k] = True
                    self.reason[k] = f"structure: plane at floor height ({floor_h:.2f} m)"
        for c in self.contacts:  # a plane lying in a structural plane it touches is part of it
            for a, b, _, _, _ in c.sides():
                if not structure[a] and structure[b] and _coplanar(w, a, b, c):
                    structure[a] = True
                    self.reason[a] = f"structure: coplanar with #{w.prims[b].id}"
        self.state[structure] = _ATTACHED
        return structure

    def run(self) -> Attachment:
        w = self.w
        # rigid links join bodies; standing on an upward plane does not
        rigid = [
            c
            for c in self.contacts
            if not ((c.rest_ij and w.support[c.j]) or (c.rest_ji and w.support[c.i]))
        ]
        n = len(w.prims)
        for _ in range(2 * n + 2):
            alive = (self.state == _UNDECIDED) & ~self.sparse
            if not alive.any():
                break
            rows = [c.i for c in rigid if alive[c.i] and alive[c.j]]
            cols = [c.j for c in rigid if alive[c.i] and alive[c.j]]
            graph = coo_matrix((np.ones(len(rows)), (rows, cols)), shape=(n, n))
            comp = connected_components(graph, directed=False)[1]
            groups = [np.flatnonzero(alive & (comp == g)) for g in np.unique(comp[alive])]
            groups = sorted(_join_legs(w, groups), key=lambda g: float(w.bottom[g].min()))
            if not self._pass(groups, force=False):
                self._pass(groups, force=True)  # a body waiting on a body that waits on it
        self._follow_sparse()
        lone = self.body < 0
        self.body[lone] = self.n_body + np.arange(int(lone.sum()))
        pairs = np.array([(c.i, c.j) for c in self.all_contacts], dtype=np.intp).reshape(-1, 2)
        return Attachment(self.state == _FREE, self.body, tuple(self.reason), pairs)

    def _pass(self, groups, *, force: bool) -> bool:
        """Decide the bodies that can be decided; with ``force``, the first one. Whether any."""
        changed = False
        for g in groups:
            if (self.state[g] != _UNDECIDED).any():
                continue  # split by an earlier decision of this pass: regroup first
            verdict = self._decide(g, force=force)
            if verdict is None:
                continue
            members, state, why = verdict
            self.state[members] = state
            self.body[members] = self.n_body
            for m in members:
                self.reason[m] = why
            self.n_body += 1
            changed = True
            if force:
                break
        return changed

    def _decide(self, g, *, force: bool):
        """Verdict ``(members, state, reason)`` for body ``g``, or None to wait for a body it
        stands on."""
        w, state, structure = self.w, self.state, self.structure
        inside = np.zeros(len(state), bool)
        inside[g] = True
        rests, mounts, waits = [], [], False
        for c in self.contacts:
            for m, o, si, so, rest in c.sides():
                if not inside[m] or inside[o]:
                    continue
                if state[o] == _UNDECIDED:
                    waits |= rest  # it stands on a body not decided yet
                elif rest and (w.support[o] or not structure[o]):
                    rests.append((m, o, si, so))
                else:
                    mounts.append((m, o))
        to_structure = [o for _, o in mounts if structure[o]]
        if to_structure:
            return g, _ATTACHED, f"rigidly touches structure {w.ids(to_structure)}"
        to_fixed = [(m, o) for m, o in mounts if state[o] == _ATTACHED]
        if to_fixed:  # joined to something fixed: those members are fixed; the rest waits
            members = np.array(sorted({m for m, _ in to_fixed}))
            return members, _ATTACHED, f"rigidly touches fixed {w.ids(o for _, o in to_fixed)}"
        size = _body_size(w, w.of(g))
        if size >= w.params.structure_extent_m:
            return g, _ATTACHED, f"body of {len(g)} primitive(s) spans {size:.2f} m"
        if waits and not force:
            return None
        if rests:
            under = [o for _, o, _, _ in rests]
            spans = _spans_between(w, rests)
            if spans:
                return g, _ATTACHED, spans
            tip = _tip_angle_deg(w, g, np.concatenate([si for _, _, si, _ in rests]))
            if tip >= w.params.min_tip_deg:
                return g, _FREE, f"stands on {w.ids(under)} (tips at {tip:.0f} deg)"
            fixed_under = [(m, o) for m, o, _, _ in rests if state[o] == _ATTACHED]
            if not fixed_under:
                return g, _FREE, f"part of the free body under it ({w.ids(under)})"
            members = np.array(sorted({m for m, _ in fixed_under}))
            why = (
                f"fixed to {w.ids(o for _, o in fixed_under)}: its body cannot stand on its "
                f"own (tips at {tip:.0f} deg)"
            )
            return members, _ATTACHED, why
        if mounts:
            return g, _FREE, f"rigidly joined to free {w.ids(o for _, o in mounts)}"
        if w.params.floating_attached:
            return g, _ATTACHED, "touches nothing: held by something unseen"
        return g, _FREE, "touches nothing"

    def _follow_sparse(self) -> None:
        w = self.w
        for k in np.flatnonzero(self.sparse & (self.state == _UNDECIDED)):
            touch = np.zeros(len(w.prims))
            for c in self.all_contacts:
                for m, o, _, _, _ in c.sides():
                    if m == k and not self.sparse[o]:
                        touch[o] += len(c.si) + len(c.sj)
            if touch.any():
                o = int(np.argmax(touch))
                self.state[k], self.body[k] = self.state[o], self.body[o]
                self.reason[k] = f"sparse (flying pixels?): follows #{w.prims[o].id}"
            else:
                self.state[k] = _ATTACHED if w.params.floating_attached else _FREE
                self.reason[k] = "sparse (flying pixels?), touches nothing"


def _spans_between(w: _World, rests) -> str:
    """Why a cylinder resting on two or more supports is mounted between them (it ends on
    them, within ``end_overhang_m`` of each end, as a rail between posts), or ``""``. A pipe
    lying loose on posts overhangs them."""
    for m in {m for m, _, _, _ in rests}:
        p = w.prims[m]
        if not isinstance(p, Cylinder):
            continue
        under = [(o, so) for mm, o, _, so in rests if mm == m]
        if len({o for o, _ in under}) < 2:
            continue
        axis = np.asarray(p.axis)
        t0, t1 = np.quantile(w.samples[w.own[m]] @ axis, [0.02, 0.98])
        at = np.array([float(np.mean(w.samples[so] @ axis)) for _, so in under])
        over = max(at.min() - t0, t1 - at.max())
        if over <= w.params.end_overhang_m:
            return (
                f"ends on its supports {w.ids(o for o, _ in under)} (overhang {over:.2f} m): "
                "mounted between them"
            )
    return ""


def _join_legs(w: _World, groups):
    """Join a thin body (a post no wider than ``leg_width_m``) to a body that stands on the
    same level, rises above it and covers it with its shadow: a chair leg whose joint with the
    seat is hidden."""
    if len(groups) < 2:
        return groups
    samp = [w.of(g) for g in groups]
    width = np.array([_body_size(w, s, horizontal=True) for s in samp])
    lo = np.array([np.quantile(w.height[s], 0.02) if len(s) else np.inf for s in samp])
    hi = np.array([np.quantile(w.height[s], 0.98) if len(s) else -np.inf for s in samp])
    hulls: dict[int, np.ndarray | None] = {}
    parent = list(range(len(groups)))
    for a in np.flatnonzero((width <= w.params.leg_width_m) & np.isfinite(lo)):
        v = float(np.median(w.tol[samp[a]]))
        for b in np.flatnonzero((width > w.params.leg_width_m) & (hi >= hi[a] + v)):
            if abs(lo[b] - lo[a]) > v or len(samp[b]) < 3:
                continue
            if b not in hulls:
                try:
                    hulls[b] = ConvexHull(w.flat[samp[b]], qhull_options="QJ").equations
                except QhullError:
                    hulls[b] = None
            eq = hulls[b]
            if (
                eq is not None
                and ((w.flat[samp[a]] @ eq[:, :2].T + eq[:, 2]).max(1) <= 0).mean() >= 0.9
            ):
                parent[a] = int(b)
                break
    joined: dict[int, list[np.ndarray]] = {}
    for a, g in enumerate(groups):
        joined.setdefault(parent[a], []).append(g)  # legs join bodies that are no legs
    return [np.sort(np.concatenate(v)) for v in joined.values()]


def _unique_rows(cells):
    """Index of the first of each distinct row of ``cells`` (N, 3) int, the rows in increasing
    lexicographic order: ``numpy.unique(cells, axis=0, return_index=True)[1]``, from one code
    per row."""
    if len(cells) == 0:
        return np.zeros(0, np.intp)
    c = cells - cells.min(axis=0)
    dims = c.max(axis=0) + 1
    if float(dims[0]) * dims[1] * dims[2] >= 2.0**62:
        return np.unique(cells, axis=0, return_index=True)[1]
    return np.unique((c[:, 0] * dims[1] + c[:, 1]) * dims[2] + c[:, 2], return_index=True)[1]


def _tree(p):
    """KD-tree of ``p`` built for one use: a sliding-midpoint tree builds faster."""
    return cKDTree(p, balanced_tree=False, compact_nodes=False)


def _body_size(w: _World, s, *, horizontal: bool = False) -> float:
    """Largest horizontal (and, unless ``horizontal``, vertical) extent of samples ``s``, m,
    between their 2 % and 98 % quantiles."""
    if len(s) < 2:
        return 0.0
    xy = w.flat[s] - w.flat[s].mean(axis=0)
    major = np.linalg.svd(xy[:: max(1, len(xy) // 5000)], full_matrices=False)[2][0]
    lo, hi = np.quantile(xy @ major, [0.02, 0.98])
    if horizontal:
        return float(hi - lo)
    hlo, hhi = np.quantile(w.height[s], [0.02, 0.98])
    return float(max(hi - lo, hhi - hlo))


def _tip_angle_deg(w: _World, g, touch) -> float:
    """Angle body ``g`` must tilt before its centre of mass passes the edge of its support
    polygon (hull of the contact samples ``touch``), degrees; negative when the centre is
    outside the polygon (the body would fall)."""
    body = w.of(g)
    # one sample per cell: a surface fitted twice (two overlapping planes) counts once
    cell = np.floor(np.column_stack([w.flat[body], w.height[body]]) / w.params.sample_spacing_m)
    body = body[_unique_rows(cell.astype(np.int64))]
    com_xy, com_h = w.flat[body].mean(axis=0), float(w.height[body].mean())
    touch = np.unique(touch)
    xy = w.flat[touch]
    inside = -float(np.linalg.norm(xy - com_xy, axis=1).min())
    if len(xy) >= 3:
        try:
            eq = ConvexHull(xy, qhull_options="QJ").equations
            inside = float(-(eq[:, :2] @ com_xy + eq[:, 2]).max())
        except QhullError:
            pass
    lever = max(com_h - float(np.median(w.height[touch])), 1e-3)
    return float(np.degrees(np.arctan2(inside, lever)))
