"""Scoring extracted primitives against ground truth (per-point labels).

A predicted primitive matches a ground-truth one when both have the same type and the IoU of
their point sets is at least ``min_iou`` (0.5); matching is one-to-one (greedy by IoU, which is
exact for IoU > 0.5 since such a match is unique). F1 = 2PR / (P + R).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.sparse import coo_matrix


@dataclass(frozen=True)
class Recovery:
    """Primitive-recovery scores and the matched pairs ``(predicted id, ground-truth id, iou)``."""

    precision: float
    recall: float
    f1: float
    matches: tuple[tuple[int, int, float], ...]
    n_predicted: int
    n_ground_truth: int


def label_iou(pred: npt.ArrayLike, gt: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """IoU matrix (P, G) between the point sets of non-negative labels of two labelings."""
    pred, gt = np.asarray(pred), np.asarray(gt)
    if pred.shape != gt.shape:
        raise ValueError(f"label arrays differ in length: {pred.shape} vs {gt.shape}")
    n_p = int(pred.max(initial=-1)) + 1
    n_g = int(gt.max(initial=-1)) + 1
    both = (pred >= 0) & (gt >= 0)
    inter = coo_matrix(
        (np.ones(int(both.sum())), (pred[both], gt[both])), shape=(n_p, n_g)
    ).toarray()
    size_p = np.bincount(pred[pred >= 0], minlength=n_p).astype(float)
    size_g = np.bincount(gt[gt >= 0], minlength=n_g).astype(float)
    union = size_p[:, None] + size_g[None, :] - inter
    return np.divide(inter, union, out=np.zeros_like(inter), where=union > 0)


def primitive_recovery(
    pred_labels: npt.ArrayLike,
    pred_types: list[str],
    gt_labels: npt.ArrayLike,
    gt_types: list[str],
    *,
    min_iou: float = 0.5,
    gt_min_points: int = 0,
) -> Recovery:
    """Match predicted to ground-truth primitives by type and point IoU; return P, R, F1.

    Ground-truth primitives with fewer than ``gt_min_points`` labelled points are not counted
    (they were not seen well enough to be recoverable); predictions matching nothing count as
    false positives.
    """
    pred_labels, gt_labels = np.asarray(pred_labels), np.asarray(gt_labels)
    iou = label_iou(pred_labels, gt_labels)
    n_g = len(gt_types)
    counts = np.bincount(gt_labels[gt_labels >= 0], minlength=n_g)
    counted_gt = np.flatnonzero(counts[:n_g] >= max(gt_min_points, 1))
    ious = iou[:, counted_gt] if iou.size else np.zeros((len(pred_types), len(counted_gt)))
    same = np.array(
        [[pred_types[p] == gt_types[g] for g in counted_gt] for p in range(len(pred_types))]
    )
    score = np.where(same.reshape(ious.shape), ious, 0.0) if ious.size else ious
    matches = []
    used_p, used_g = set(), set()
    for flat in np.argsort(-score, axis=None):
        p, j = np.unravel_index(flat, score.shape)
        if score[p, j] < min_iou:
            break
        if p in used_p or j in used_g:
            continue
        used_p.add(p)
        used_g.add(j)
        matches.append((int(p), int(counted_gt[j]), float(score[p, j])))
    tp = len(matches)
    precision = tp / len(pred_types) if pred_types else 0.0
    recall = tp / len(counted_gt) if len(counted_gt) else 0.0
    f1 = 2 * precision * recall / (precision + recall) if tp else 0.0
    return Recovery(precision, recall, f1, tuple(matches), len(pred_types), len(counted_gt))
