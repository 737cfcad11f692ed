"""Wall time and peak RSS of segmenting a ~1.5 M-point cloud (LCCP and the Euclidean baseline).

Input: ``afford.geometry.synthetic.make_scene("obstacle", n_views=6)`` (six fused Kinect-like
views of a room, 1.84 M rows of which ~1.49 M valid), written once to a temporary ``.npy``.
Each configuration then runs in a fresh child process so that its peak RSS
(``resource.getrusage(RUSAGE_SELF).ru_maxrss``) is its own; ``rss_before_mb`` is the peak after
loading the cloud, before segmenting; ``cpu_s`` is the process CPU time (less sensitive to other
users of the machine than ``wall_s``). One JSON line per configuration.

Configurations: LCCP with the library defaults (tuned on mOSD table-tops: 4 mm voxels, 5 cm
seeds), LCCP at room scale (1 cm voxels, 10 cm seeds), and Euclidean clustering (2 cm on 5 mm
voxels). Target (issue 3): <= 5 s on this 2-core machine. Timings on a shared machine are noisy.

Each child first segments 20 k points once (warm-up: imports, thread pools), reported as
``warmup_s`` and not counted in ``wall_s``.

Run: ``.venv/bin/python bench/segment.py [--repeat 1]``.
"""

from __future__ import annotations

import argparse
import json
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

CONFIGS = {
    "lccp_defaults": {"method": "lccp", "kwargs": {}},
    "lccp_room_1cm": {"method": "lccp", "kwargs": {"voxel_m": 0.01, "seed_m": 0.1}},
    "euclidean_2cm": {"method": "euclidean", "kwargs": {"tolerance_m": 0.02}},
}


def _peak_rss_mb() -> float:
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0  # kB on Linux


def child(name: str, data: Path, repeat: int) -> None:
    from afford.geometry.segment import euclidean_segments, lccp

    arrays = np.load(data)
    points, cams = arrays["points"], arrays["camera_origins"]
    cfg = CONFIGS[name]

    def run(pts):
        if cfg["method"] == "lccp":
            return lccp(pts, camera_origins=cams, **cfg["kwargs"])
        return euclidean_segments(pts, **cfg["kwargs"])

    # Warm-up on 20 k points: first-call costs (lazy imports, thread pools) are not
    # segmentation work; they are reported apart as warmup_s.
    t0 = time.perf_counter()
    run(points[np.isfinite(points).all(axis=1)][:20000])
    warmup_s = time.perf_counter() - t0
    rss_before = _peak_rss_mb()
    walls, cpus = [], []
    for _ in range(repeat):
        c0 = time.process_time()
        t0 = time.perf_counter()
        labels = run(points)
        walls.append(time.perf_counter() - t0)
        cpus.append(time.process_time() - c0)
    print(
        json.dumps(
            {
                "bench": "segment",
                "config": name,
                "method": cfg["method"],
                "params": cfg["kwargs"],
                "n_points": len(points),
                "n_valid": int(np.isfinite(points).all(axis=1).sum()),
                "n_segments": int(labels.max() + 1),
                "wall_s": round(min(walls), 3),
                "wall_s_all": [round(w, 3) for w in walls],
                "warmup_s": round(warmup_s, 3),
                "cpu_s": round(min(cpus), 3),
                "n_segments_ge_100_points": int((np.bincount(labels[labels >= 0]) >= 100).sum()),
                "peak_rss_mb": round(_peak_rss_mb(), 1),
                "rss_before_mb": round(rss_before, 1),
            }
        ),
        flush=True,
    )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1, help="runs per configuration (min reported)")
    ap.add_argument("--config", action="append", choices=sorted(CONFIGS), help="subset to run")
    ap.add_argument("--child", help=argparse.SUPPRESS)
    ap.add_argument("--data", type=Path, help=argparse.SUPPRESS)
    args = ap.parse_args()
    if args.child:
        child(args.child, args.data, args.repeat)
        return
    from afford.geometry.synthetic import make_scene

    t0 = time.perf_counter()
    synth = make_scene("obstacle", n_views=6)
    gen_s = time.perf_counter() - t0
    scene = synth.scene
    print(
        json.dumps(
            {
                "bench": "segment",
                "input": "make_scene('obstacle', n_views=6)",
                "n_points": scene.n_points,
                "n_valid": scene.n_valid,
                "generate_s": round(gen_s, 2),
            }
        ),
        flush=True,
    )
    with tempfile.TemporaryDirectory() as tmp:
        data = Path(tmp) / "cloud.npz"
        np.savez(data, points=scene.points, camera_origins=scene.camera_origins)
        for name in args.config or list(CONFIGS):
            subprocess.run(
                [
                    sys.executable,
                    __file__,
                    "--child",
                    name,
                    "--data",
                    str(data),
                    "--repeat",
                    str(args.repeat),
                ],
                check=True,
            )


if __name__ == "__main__":
    main()
