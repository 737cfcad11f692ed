"""Primitive-recovery accuracy of Algorithm 1 on the built-in generated scenes, per scene and seed.

A match is same type and inlier IoU >= 0.5, one-to-one; ground-truth primitives with fewer than
200 points are not counted. Prints one JSON line per (scene, seed): F1, precision, recall, the
parts missed and the parameter error of each matched part (plane normal, deg; radius, %); then
the mean F1.
Run: ``.venv/bin/python bench/recovery.py [--seeds 0,1] [--views 3] [--segmentation euclidean]``.
Thresholds were tuned on seeds 0-1; seeds 2-3 are the held-out check.

``--bare`` scores each scene and seed twice: with its sensor rays, and fused into one bare
world-frame cloud (x y z only, no sensor positions: ``make_scene(..., bare=True)``, as a SLAM
system writes it; ``--fuse-voxel`` voxel-fuses it too); each line then carries both F1 and
their difference. The bare cloud is scored as users hand it over, its points rounded to
float32 (``afford demo --bare`` writes ``cloud.ply`` as x y z float32): ``bare_f1``,
``bare_precision``, ``bare_recall``, ``bare_seconds`` are the float32 cloud's, and
``bare_f1_float64`` the in-memory float64 cloud's (issue 14: a sub-micrometre rounding once cost
0.1 F1). The bare-cloud noise estimate was tuned on seeds 0-1.
"""

import argparse
import dataclasses
import json
import time

import numpy as np
from afford.geometry.decompose import extract_primitives
from afford.geometry.recovery import primitive_recovery
from afford.geometry.synthetic import SCENES, make_scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="0,1", help="comma-separated seeds (noise and RANSAC)")
    ap.add_argument("--views", type=int, default=3)
    ap.add_argument("--segmentation", choices=("euclidean", "lccp"), default="euclidean")
    ap.add_argument("--bare", action="store_true", help="also score the bare fused cloud")
    ap.add_argument("--fuse-voxel", type=float, default=None, help="with --bare: SLAM voxel, m")
    ap.add_argument("--scenes", default=",".join(SCENES), help="comma-separated scene names")
    args = ap.parse_args()
    f1s, bare_f1s, bare_f1s_64 = [], [], []
    for name in args.scenes.split(","):
        for seed in (int(s) for s in args.seeds.split(",")):
            if args.bare:
                bare = make_scene(name, n_views=args.views, seed=seed, bare=True,
                                  fuse_voxel_m=args.fuse_voxel)  # fmt: skip
                as_ply = dataclasses.replace(
                    bare.scene, points=bare.scene.points.astype(np.float32).astype(np.float64)
                )  # what a float32 PLY of the cloud holds
                t0 = time.perf_counter()
                ex = extract_primitives(as_ply, seed=seed)
                bare_seconds = time.perf_counter() - t0
                bare_rec = primitive_recovery(
                    ex.labels, [p.type for p in ex.primitives], bare.labels,
                    [p.type for p in bare.primitives], gt_min_points=200,
                )  # fmt: skip
                bare_f1s.append(bare_rec.f1)
                ex = extract_primitives(bare.scene, seed=seed)
                bare_f1_64 = primitive_recovery(
                    ex.labels, [p.type for p in ex.primitives], bare.labels,
                    [p.type for p in bare.primitives], gt_min_points=200,
                ).f1  # fmt: skip
                bare_f1s_64.append(bare_f1_64)
            synth = make_scene(name, n_views=args.views, seed=seed)
            segments = None
            if args.segmentation == "lccp":
                from afford.geometry.segment import lccp

                segments = lccp(synth.scene.points, camera_origins=synth.scene.camera_origins)
            t0 = time.perf_counter()
            ex = extract_primitives(synth.scene, seed=seed, segments=segments)
            seconds = time.perf_counter() - t0
            rec = primitive_recovery(
                ex.labels, [p.type for p in ex.primitives], synth.labels,
                [p.type for p in synth.primitives], gt_min_points=200,
            )  # fmt: skip
            matched = {g for _, g, _ in rec.matches}
            missed = [
                synth.parts[g] for g in range(len(synth.parts))
                if g not in matched and (synth.labels == g).sum() >= 200
            ]  # fmt: skip
            errors = {}
            for pid, g, _ in rec.matches:
                fit, truth = ex.primitives[pid], synth.primitives[g]
                if truth.type == "plane":
                    cos = min(1.0, abs(float(np.dot(fit.normal, truth.normal))))
                    errors[synth.parts[g]] = f"{np.degrees(np.arccos(cos)):.1f} deg"
                else:
                    errors[synth.parts[g]] = f"{100 * (fit.radius / truth.radius - 1):+.1f} %"
            f1s.append(rec.f1)
            line = {"bench": "recovery", "scene": name, "seed": seed,
                    "segmentation": args.segmentation, "f1": round(rec.f1, 3),
                    "precision": round(rec.precision, 3),
                    "recall": round(rec.recall, 3), "seconds": round(seconds, 2),
                    "missed": missed, "errors": errors}  # fmt: skip
            if args.bare:
                line.update({"bare_f1": round(bare_rec.f1, 3),
                             "bare_f1_float64": round(bare_f1_64, 3),
                             "bare_minus_rays": round(bare_rec.f1 - rec.f1, 3),
                             "bare_precision": round(bare_rec.precision, 3),
                             "bare_recall": round(bare_rec.recall, 3),
                             "bare_points": bare.scene.n_points,
                             "bare_seconds": round(bare_seconds, 2)})  # fmt: skip
            print(json.dumps(line), flush=True)
    summary = {"bench": "recovery", "seeds": args.seeds, "mean_f1": round(np.mean(f1s), 3)}
    if args.bare:
        summary["mean_bare_f1"] = round(float(np.mean(bare_f1s)), 3)
        summary["mean_bare_f1_float64"] = round(float(np.mean(bare_f1s_64)), 3)
    print(json.dumps(summary))


if __name__ == "__main__":
    main()
