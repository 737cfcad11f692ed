"""Primitive-recovery accuracy of Algorithm 1 on the built-in generated scenes, per scene and seed.

A match is same type and inlier IoU >= 0.5, one-to-one; ground-truth primitives with fewer than
200 points are not counted. Prints one JSON line per (scene, seed): F1, precision, recall, the
parts missed and the parameter error of each matched part (plane normal, deg; radius, %); then
the mean F1.
Run: ``.venv/bin/python bench/recovery.py [--seeds 0,1] [--views 3] [--segmentation euclidean]``.
Thresholds were tuned on seeds 0-1; seeds 2-3 are the held-out check.
"""

import argparse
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
    args = ap.parse_args()
    f1s = []
    for name in SCENES:
        for seed in (int(s) for s in args.seeds.split(",")):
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
            print(json.dumps({"bench": "recovery", "scene": name, "seed": seed,
                              "segmentation": args.segmentation, "f1": round(rec.f1, 3),
                              "precision": round(rec.precision, 3),
                              "recall": round(rec.recall, 3), "seconds": round(seconds, 2),
                              "missed": missed, "errors": errors}), flush=True)  # fmt: skip
    print(json.dumps({"bench": "recovery", "seeds": args.seeds, "mean_f1": round(np.mean(f1s), 3)}))


if __name__ == "__main__":
    main()
