"""Benchmark: primitive extraction on a ~1.5 M-point generated scene, against open3d's plane loop.

Prints JSON lines: per-stage and total wall time, peak RSS, points/s, and the time of open3d's
own plane-only loop (``segment_plane`` repeated until 5 % of the points remain) on the same
cloud, with the ratio.
``cpu_s`` is the process CPU time of the extraction (all threads). ``--bare`` extracts from the
views fused into one bare x y z cloud without sensor positions (issue 14: 1.5 M points in
<= 10 s), rounded to float32 as users hand it over (``afford demo --bare`` writes ``cloud.ply``
as x y z float32): the times, ``f1`` and ``n_primitives`` are those of the float32 cloud, and
``f1_float64`` / ``n_primitives_float64`` those of the in-memory float64 cloud, extracted once
more (``--no-float64`` skips that second run).
Run: ``.venv/bin/python bench/decompose_speed.py [--views 6] [--scene obstacle] [--bare]``.
Targets (issue 2): total <= 10 s, peak RSS <= 2.5 GB, no slower than the open3d loop.
"""

import argparse
import dataclasses
import json
import resource
import time

import numpy as np
import open3d as o3d
from afford.geometry.decompose import extract_primitives
from afford.geometry.recovery import primitive_recovery
from afford.geometry.synthetic import make_scene


def peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0


def open3d_plane_loop(points: np.ndarray, *, threshold_m: float, seed: int) -> tuple[float, int]:
    o3d.utility.random.seed(seed)
    pcd = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points))
    t0 = time.perf_counter()
    n0, planes = len(points), 0
    while len(pcd.points) > 0.05 * n0 and planes < 200:
        _, inliers = pcd.segment_plane(threshold_m, 3, 1000)
        if len(inliers) < 50:
            break
        pcd = pcd.select_by_index(inliers, invert=True)
        planes += 1
    return time.perf_counter() - t0, planes


def rounded_to_float32(scene):
    """``scene`` with its points rounded to float32 and back: what a float32 PLY of it holds."""
    return dataclasses.replace(scene, points=scene.points.astype(np.float32).astype(np.float64))


def recovery_f1(ex, synth) -> tuple[float, float, float]:
    """F1, precision and recall of extraction ``ex`` against the generated truth ``synth``."""
    rec = primitive_recovery(
        ex.labels,
        [p.type for p in ex.primitives],
        synth.labels,
        [p.type for p in synth.primitives],
        gt_min_points=200,
    )
    return rec.f1, rec.precision, rec.recall


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--scene", default="obstacle")
    ap.add_argument("--views", type=int, default=6)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--bare", action="store_true", help="one bare x y z cloud, no sensors")
    ap.add_argument("--no-open3d", action="store_true", help="skip open3d's plane loop")
    ap.add_argument(
        "--no-float64", action="store_true", help="with --bare: skip the float64 cloud's F1"
    )
    args = ap.parse_args()
    synth = make_scene(args.scene, n_views=args.views, seed=args.seed, bare=args.bare)
    scene = rounded_to_float32(synth.scene) if args.bare else synth.scene
    base = {
        "bench": "extract",
        "scene": args.scene + (" (bare)" if args.bare else ""),
        "n_points": scene.n_points,
        "n_valid": scene.n_valid,
    }
    t0, c0 = time.perf_counter(), time.process_time()
    ex = extract_primitives(scene, seed=args.seed)
    total, cpu = time.perf_counter() - t0, time.process_time() - c0
    f1, precision, recall = recovery_f1(ex, synth)
    line = {
        **base,
        "total_s": round(total, 3),
        "cpu_s": round(cpu, 3),
        "stages_s": {k: round(v, 3) for k, v in ex.timings_s.items()},
        "points_per_s": round(scene.n_valid / total),
        "peak_rss_mb": round(peak_rss_mb()),
        "n_primitives": len(ex.primitives),
        "f1": round(f1, 3),
        "precision": round(precision, 3),
        "recall": round(recall, 3),
    }
    if args.bare:
        line["points_dtype"] = "float32"
        if not args.no_float64:
            ex64 = extract_primitives(synth.scene, seed=args.seed)
            line["n_primitives_float64"] = len(ex64.primitives)
            line["f1_float64"] = round(recovery_f1(ex64, synth)[0], 3)
    print(json.dumps(line))
    if args.no_open3d:
        return
    o3d_s, planes = open3d_plane_loop(scene.points[scene.valid], threshold_m=0.02, seed=args.seed)
    print(
        json.dumps(
            {
                **base,
                "open3d_plane_loop_s": round(o3d_s, 3),
                "open3d_planes": planes,
                "afford_over_open3d": round(total / o3d_s, 3),
                # the same without the contact analysis (free_standing), which open3d lacks too
                "primitives_over_open3d": round(
                    (total - ex.timings_s.get("attachment", 0.0)) / o3d_s, 3
                ),
                "peak_rss_mb": round(peak_rss_mb()),
            }
        )
    )


if __name__ == "__main__":
    main()
