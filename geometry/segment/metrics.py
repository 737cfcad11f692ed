"""Scores of a point-cloud segmentation against per-point ground-truth object labels.

Definitions (every valid, labelled point counts once; points with ground truth < 0 are ignored):

- Each segment ``s`` is *assigned* to the ground-truth object ``g(s)`` it shares most points with
  (Richtsfeld et al. 2012 [1]_; Stein et al. 2014 [2]_ score LCCP the same way).
- For each object ``g`` its *main segment* is the assigned segment with the largest overlap.
- A point of object ``g`` in segment ``s`` is **correct** when ``s`` is ``g``'s main segment,
  **over-segmented** when ``s`` is another segment assigned to ``g`` (the object was split) or
  the point has no segment (-1), and **under-segmented** when ``g(s) != g`` (the point was merged
  into a segment dominated by another object).
- ``over_segmentation`` and ``under_segmentation`` are those point fractions; with the correct
  fraction they sum to 1.
- ``weighted_overlap``: for each object the best IoU ``|g & s| / |g | s|`` over all segments,
  averaged with weights ``|g|`` (table parts pooled into one object, as PCL's LCCP paper scores
  mOSD); ``objects_overlap`` is the same with the table left out.

References
----------
.. [1] A. Richtsfeld, T. Moerwald, J. Prankl, M. Zillich, M. Vincze, "Segmentation of Unknown
       Objects in Indoor Environments", IROS 2012 (the OSD dataset and the over/under rates).
.. [2] S. C. Stein, M. Schoeler, J. Papon, F. Woergoetter, "Object Partitioning using Local
       Convexity", CVPR 2014 (weighted overlap on mOSD).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

__all__ = ["SegmentationScores", "mosd_objects", "segmentation_scores"]

TABLE = 0
"""Object id of the (pooled) table in `mosd_objects`."""


def mosd_objects(label_field: npt.ArrayLike) -> npt.NDArray[np.int64]:
    """Object id per point from an mOSD ``label`` field.

    0 (NaN point) -> -1 (ignored); 1..9 (table parts) -> 0 (`TABLE`, pooled); ``L >= 10`` ->
    ``L // 10`` (so 20..29 is object 2, 30..39 object 3, ...).
    """
    lab = np.asarray(label_field).astype(np.int64)
    out = lab // 10
    out[(lab >= 1) & (lab <= 9)] = TABLE
    out[lab <= 0] = -1
    return out


@dataclass(frozen=True)
class SegmentationScores:
    """Scores of one segmentation (see the module docstring for the definitions)."""

    weighted_overlap: float
    objects_overlap: float
    over_segmentation: float
    under_segmentation: float
    n_points: int
    n_objects: int
    n_segments: int
    object_iou: dict[int, float] = field(default_factory=dict)
    object_size: dict[int, int] = field(default_factory=dict)

    def as_dict(self) -> dict[str, object]:
        """Plain dict for JSON output."""
        return {
            "weighted_overlap": self.weighted_overlap,
            "objects_overlap": self.objects_overlap,
            "over_segmentation": self.over_segmentation,
            "under_segmentation": self.under_segmentation,
            "n_points": self.n_points,
            "n_objects": self.n_objects,
            "n_segments": self.n_segments,
            "object_iou": {str(k): v for k, v in self.object_iou.items()},
        }


def segmentation_scores(
    segments: npt.ArrayLike, objects: npt.ArrayLike, *, table: int | None = TABLE
) -> SegmentationScores:
    """Score per-point ``segments`` against per-point ground-truth ``objects``.

    Parameters
    ----------
    segments : (N,) int
        Segment id per point; -1 = no segment.
    objects : (N,) int
        Ground-truth object id per point; negative = ignore the point.
    table : int or None
        Object id of the support surface, left out of ``objects_overlap``.

    Returns
    -------
    SegmentationScores
    """
    seg = np.asarray(segments).astype(np.int64).ravel()
    obj = np.asarray(objects).astype(np.int64).ravel()
    if seg.shape != obj.shape:
        raise ValueError(f"segments: shape {seg.shape} differs from objects {obj.shape}")
    use = obj >= 0
    seg, obj = seg[use], obj[use]
    n = len(obj)
    if n == 0:
        raise ValueError("objects: no labelled point to score")
    g_ids, g = np.unique(obj, return_inverse=True)
    g = g.reshape(-1)
    s_ids, s = np.unique(seg, return_inverse=True)
    s = s.reshape(-1)
    seg_none = s_ids < 0
    ng, ns = len(g_ids), len(s_ids)
    inter = np.bincount(g * ns + s, minlength=ng * ns).reshape(ng, ns).astype(np.int64)
    g_size = inter.sum(axis=1)
    s_size = inter.sum(axis=0)
    union = g_size[:, None] + s_size[None, :] - inter
    iou = np.where(union > 0, inter / np.maximum(union, 1), 0.0)
    iou[:, seg_none] = 0.0
    best_iou = iou.max(axis=1)
    weighted = float((best_iou * g_size).sum() / g_size.sum())
    is_obj = g_ids != table if table is not None else np.ones(ng, dtype=bool)
    objects_only = (
        float((best_iou * g_size)[is_obj].sum() / g_size[is_obj].sum()) if is_obj.any() else 1.0
    )
    # assignment of segments to objects, and each object's main segment
    owner = np.argmax(inter, axis=0)  # (ns,)
    assigned = np.zeros((ng, ns), dtype=bool)
    assigned[owner, np.arange(ns)] = True
    assigned[:, seg_none] = False
    overlap_assigned = np.where(assigned, inter, -1)
    main = np.argmax(overlap_assigned, axis=1)
    has_main = overlap_assigned.max(axis=1) > 0
    correct = int(inter[np.arange(ng), main][has_main].sum())
    under = int((s_size - inter[owner, np.arange(ns)])[~seg_none].sum())
    over = n - correct - under
    return SegmentationScores(
        weighted_overlap=weighted,
        objects_overlap=objects_only,
        over_segmentation=over / n,
        under_segmentation=under / n,
        n_points=n,
        n_objects=int(ng),
        n_segments=int((~seg_none).sum()),
        object_iou={int(k): float(v) for k, v in zip(g_ids, best_iou, strict=True)},
        object_size={int(k): int(v) for k, v in zip(g_ids, g_size, strict=True)},
    )
