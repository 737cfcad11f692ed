"""`attachment` and `free_standing`: the input checked, then the four steps run in order."""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import numpy.typing as npt

from .._types import unit
from ..primitives import Plane
from .bodies import _Decision
from .contacts import _contacts
from .params import Attachment, AttachmentInputError, AttachmentParams, Primitive
from .samples import _world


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
    w = _world(prims, pts, pos, up_v, camera_origins, params)  # step 1 (and 2's dimensions)
    contacts = _contacts(w)  # step 3; steps 2 (structure) and 4 (bodies) decide on them
    return _Decision(w, floor_h, contacts).run()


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
