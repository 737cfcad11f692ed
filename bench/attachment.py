"""Agreement of `afford.geometry.attachment.free_standing` with the ground-truth attachment.

On the built-in generated scenes: each extracted primitive takes the ground-truth part most of
its (ground-truth-labelled) points lie on; primitives without such points are not scored. The
truth: floor, walls, tunnel, stairs, handrails and their posts, pipe supports, wall pipes,
counter top, sideboard, doors and handles are attached; box faces, chair parts (legs too),
balls, the mug and the obstacle pipe (it lies loose on its posts; the paper lifts it) are free.
Prints one JSON line per (scene, seed), then one summary line.

Run: ``.venv/bin/python bench/attachment.py [--seeds 0,1] [--views 3] [--oracle]``. The
parameters were tuned on seeds 0-1 (then checked on 2-3 and 4-5); ``--oracle`` scores the
ground-truth primitives and labels instead of extracted ones. Timings are of the attachment
step alone, on a shared machine: noisy.

``--time [--repeat 3]`` times the attachment step instead, as ``extract_primitives`` runs it,
on bench/decompose_speed.py's scene (obstacle, 6 views, seed 0: ~1.5 M points), together with a
fixed reference workload (an argsort of 1.5 M integers and a KD-tree of 200 k points) timed in the
same run: the ratio of the two minima is comparable across machines and loads. Target (issue
2): attachment <= 0.3 s.
"""

import argparse
import json
import re
import time

import numpy as np
from afford.geometry.attachment import attachment
from afford.geometry.decompose import ExtractParams, extract_primitives
from afford.geometry.synthetic import SCENES, make_scene
from scipy.spatial import cKDTree

#: Ground-truth parts that are attached (matched with ``re.search``); every other part is free.
ATTACHED_PARTS = re.compile(
    r"floor|wall|riser|tread|stair_side|handrail|pipe_\d|pipe_support|counter_top|sideboard"
    r"|door|handle"
)


def score(synth, primitives, labels, result):
    """Scored primitives: ``(id, part, truth_free, got_free, reason)`` for each matched one."""
    rows = []
    for k, p in enumerate(primitives):
        gt = synth.labels[labels == p.id]
        gt = gt[gt >= 0]
        if len(gt) == 0:
            continue
        part = synth.parts[int(np.bincount(gt).argmax())]
        truth = not ATTACHED_PARTS.search(part)
        rows.append((p.id, part, truth, bool(result.free[k]), result.reason[k]))
    return rows


def reference_workload() -> float:
    """Seconds of a fixed workload of the kind the attachment step does (a large argsort, a
    KD-tree build and queries), on fixed data."""
    rng = np.random.default_rng(0)
    keys = rng.integers(0, 2**40, 1_500_000)
    cloud = rng.random((200_000, 3))
    t0 = time.perf_counter()
    np.argsort(keys)
    cKDTree(cloud).query(cloud[:20_000], k=12)
    return time.perf_counter() - t0


def time_attachment(repeat: int) -> None:
    """Time ``attachment`` on bench/decompose_speed.py's scene, with the inputs extraction gives."""
    synth = make_scene("obstacle", n_views=6, seed=0)
    scene = synth.scene
    ex = extract_primitives(scene, seed=0, params=ExtractParams(attachment=False))
    valid = np.flatnonzero(scene.valid)
    args = (ex.primitives, scene.points[valid], ex.labels[valid], scene.up)
    kwargs = {
        "floor_height_m": ex.stats["floor_height"],
        "camera_origins": scene.viewpoints() if scene.camera_origins_known else None,
    }
    att, ref = [], []
    for _ in range(repeat):  # interleaved, so both see the same load
        t0 = time.perf_counter()
        attachment(*args, **kwargs)
        att.append(time.perf_counter() - t0)
        ref.append(reference_workload())
    print(
        json.dumps(
            {
                "bench": "attachment_time",
                "scene": "obstacle",
                "views": 6,
                "n_points": len(valid),
                "n_primitives": len(ex.primitives),
                "attachment_s": [round(t, 3) for t in att],
                "reference_s": [round(t, 3) for t in ref],
                "attachment_min_s": round(min(att), 3),
                "reference_min_s": round(min(ref), 3),
                "attachment_over_reference": round(min(att) / min(ref), 3),
            }
        )
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__)
    ap.add_argument("--seeds", default="0,1", help="comma-separated seeds (noise and RANSAC)")
    ap.add_argument("--views", type=int, default=3)
    ap.add_argument("--scenes", default=",".join(SCENES))
    ap.add_argument("--oracle", action="store_true", help="ground-truth primitives and labels")
    ap.add_argument("--time", action="store_true", help="time attachment on the extract scene")
    ap.add_argument("--repeat", type=int, default=3, help="timed runs with --time")
    args = ap.parse_args()
    if args.time:
        time_attachment(args.repeat)
        return
    seeds = [int(s) for s in args.seeds.split(",")]
    total = [0, 0]
    per_scene: dict[str, list[int]] = {}
    for name in args.scenes.split(","):
        for seed in seeds:
            synth = make_scene(name, n_views=args.views, seed=seed)
            t0 = time.perf_counter()
            if args.oracle:
                prims, labels = synth.primitives, synth.labels
            else:
                ex = extract_primitives(synth.scene, seed=seed)
                prims, labels = ex.primitives, ex.labels
            extract_s = time.perf_counter() - t0
            t0 = time.perf_counter()
            result = attachment(
                prims, synth.scene.points, labels, synth.scene.up,
                camera_origins=synth.scene.camera_origins,
            )  # fmt: skip
            seconds = time.perf_counter() - t0
            rows = score(synth, prims, labels, result)
            correct = sum(t == g for _, _, t, g, _ in rows)
            total[0] += correct
            total[1] += len(rows)
            agg = per_scene.setdefault(name, [0, 0])
            agg[0] += correct
            agg[1] += len(rows)
            print(
                json.dumps(
                    {
                        "scene": name,
                        "seed": seed,
                        "views": args.views,
                        "oracle": args.oracle,
                        "primitives": len(prims),
                        "scored": len(rows),
                        "correct": correct,
                        "accuracy": round(correct / max(len(rows), 1), 4),
                        "errors": [
                            {
                                "id": i,
                                "part": part,
                                "truth": "free" if t else "attached",
                                "reason": why,
                            }
                            for i, part, t, g, why in rows
                            if t != g
                        ],
                        "extract_s": round(extract_s, 2),
                        "attachment_s": round(seconds, 3),
                    }
                ),
                flush=True,
            )
    print(
        json.dumps(
            {
                "summary": True,
                "seeds": seeds,
                "oracle": args.oracle,
                "correct": total[0],
                "scored": total[1],
                "accuracy": round(total[0] / max(total[1], 1), 4),
                "per_scene": {k: round(c / max(n, 1), 4) for k, (c, n) in per_scene.items()},
            }
        )
    )


if __name__ == "__main__":
    main()
