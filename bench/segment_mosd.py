"""Segmentation accuracy on the four mOSD table-top scenes: LCCP against Euclidean clustering.

Prints one JSON line per (method, scene) and one "overall" line per method (mean over scenes;
also the point-pooled scores). Scores are defined in `afford.geometry.segment.metrics`
(weighted overlap with the table parts pooled, objects-only overlap, over- and
under-segmentation rates). LCCP runs with the library defaults, which were chosen on
``learn0`` and ``learn33`` only (``"split": "tune"``); ``test24`` and ``test55`` are held out
(``"split": "held_out"``). ``one_part_reference_*`` is the score of an oracle whose segments never
span two labelled parts of one object (test55's table is cut into 7 parts by occlusion): a
reference, not a strict bound, as a segment can join two parts that nearly touch. Wall time is
the segmentation alone (not the PCD loading), on a shared machine: treat it as noisy.

Run: ``.venv/bin/python bench/segment_mosd.py [--scenes DIR]``.
"""

from __future__ import annotations

import argparse
import json
import time
from pathlib import Path

import numpy as np
from afford.geometry.io import load_scene
from afford.geometry.segment import euclidean_segments, lccp
from afford.geometry.segment.metrics import mosd_objects, segmentation_scores

SCENES = {
    "mosd_learn0": "tune",
    "mosd_learn33": "tune",
    "mosd_test24": "held_out",
    "mosd_test55": "held_out",
}
DEFAULT_DIR = Path(__file__).resolve().parents[1].parent / "shared" / "scenes"


def methods(camera_origins: np.ndarray):
    return {
        "lccp": lambda pts: lccp(pts, camera_origins=camera_origins),
        "euclidean_2cm": lambda pts: euclidean_segments(pts, tolerance_m=0.02),
    }


def one_part_reference(label_field: np.ndarray) -> tuple[float, float]:
    """Weighted / objects-only overlap of an oracle whose segments are the labelled parts
    (labels 1..9 of the table, 20/21 of one object...): per object the largest part's share."""
    lab = np.asarray(label_field).astype(np.int64)
    lab = lab[lab > 0]
    obj = np.where(lab < 10, 0, lab // 10)
    parts, part_n = np.unique(lab, return_counts=True)
    part_obj = np.where(parts < 10, 0, parts // 10)
    ids, size = np.unique(obj, return_counts=True)
    best = np.array([part_n[part_obj == i].max() / s for i, s in zip(ids, size, strict=True)])
    w = float((best * size).sum() / size.sum())
    o = float((best * size)[ids != 0].sum() / size[ids != 0].sum())
    return w, o


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", type=Path, default=DEFAULT_DIR, help="the shared scenes folder")
    args = ap.parse_args()
    rows: dict[str, list[dict]] = {}
    pooled: dict[str, list[tuple[np.ndarray, np.ndarray]]] = {}
    for scene_id, split in SCENES.items():
        folder = args.scenes / scene_id
        if not folder.is_dir():
            print(json.dumps({"scene": scene_id, "skipped": f"not found: {folder}"}))
            continue
        scene = load_scene(folder)
        objects = mosd_objects(scene.fields["label"])
        bound_w, bound_o = one_part_reference(scene.fields["label"])
        for name, run in methods(scene.camera_origins).items():
            t0 = time.perf_counter()
            labels = run(scene.points)
            wall = time.perf_counter() - t0
            s = segmentation_scores(labels, objects)
            row = {
                "bench": "segment_mosd",
                "method": name,
                "scene": scene_id,
                "split": split,
                "n_points": scene.n_points,
                "n_valid": scene.n_valid,
                "weighted_overlap": round(s.weighted_overlap, 4),
                "objects_overlap": round(s.objects_overlap, 4),
                "over_segmentation": round(s.over_segmentation, 4),
                "under_segmentation": round(s.under_segmentation, 4),
                "n_objects": s.n_objects,
                "n_segments": s.n_segments,
                "object_iou": {k: round(v, 3) for k, v in s.object_iou.items()},
                "wall_s": round(wall, 3),
                "one_part_reference_weighted": round(bound_w, 4),
                "one_part_reference_objects": round(bound_o, 4),
            }
            print(json.dumps(row), flush=True)
            rows.setdefault(name, []).append(row)
            # pooled: offset segment and object ids per scene so they never collide
            off = 10_000 * len(pooled.get(name, []))
            pooled.setdefault(name, []).append(
                (np.where(labels >= 0, labels + off, -1), np.where(objects >= 0, objects + off, -1))
            )
    for name, rs in rows.items():
        keys = ("weighted_overlap", "objects_overlap", "over_segmentation", "under_segmentation")
        overall = {k: round(float(np.mean([r[k] for r in rs])), 4) for k in keys}
        seg = np.concatenate([p[0] for p in pooled[name]])
        obj = np.concatenate([p[1] for p in pooled[name]])
        # the table of every scene is object `off + 0`: leave all of them out of objects-only
        table_ids = {10_000 * i for i in range(len(pooled[name]))}
        p = segmentation_scores(seg, obj, table=None)
        obj_ids = [k for k in p.object_iou if k not in table_ids]
        pooled_objects = sum(p.object_iou[k] * p.object_size[k] for k in obj_ids) / sum(
            p.object_size[k] for k in obj_ids
        )
        for split in ("tune", "held_out"):
            sub = [r for r in rs if r["split"] == split]
            if sub:
                overall[f"{split}_weighted_overlap"] = round(
                    float(np.mean([r["weighted_overlap"] for r in sub])), 4
                )
                overall[f"{split}_objects_overlap"] = round(
                    float(np.mean([r["objects_overlap"] for r in sub])), 4
                )
        print(
            json.dumps(
                {
                    "bench": "segment_mosd",
                    "method": name,
                    "scene": "overall_mean",
                    "n_scenes": len(rs),
                    **overall,
                    "pooled_weighted_overlap": round(p.weighted_overlap, 4),
                    "pooled_objects_overlap": round(pooled_objects, 4),
                    "wall_s_mean": round(float(np.mean([r["wall_s"] for r in rs])), 3),
                }
            ),
            flush=True,
        )


if __name__ == "__main__":
    main()
