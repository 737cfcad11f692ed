"""The up estimate on the recorded scenes: angle to the manifest's up and time (issue 14).

A user's own file has no manifest, so `afford extract` estimates up from the cloud (the dominant
horizontal support plane, `afford.geometry.up.estimate_up`), and for RGB-D frames with camera
poses refines the poses' up the same way. Per scene this prints the angle between the estimate
and the manifest's up (recorded frames: the frame prior ``camera_optical``; each 7-Scenes frame
alone with its ground-truth pose against the manifest's gravity) and the estimate's CPU time,
median of ``--repeat`` runs in this process. Run:
``.venv/bin/python bench/up.py [--repeat 3] [--seven-step 50] [--out FILE.jsonl]``
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

os.environ.setdefault("OPENBLAS_NUM_THREADS", "1")  # as the afford command runs numpy
import numpy as np
import yaml
from afford.geometry.io import load_scene, read_cloud
from afford.geometry.up import resolve_up_info
from frame_speed import SCENES, seven_frame  # bench/ is on sys.path when run

FRAMES = (
    "pcl_office1",
    "pcl_table_scene_mug",
    "pcl_milk_cartoon_clorox",
    "pcl_region_growing_rgb",
    "mosd_learn0",
    "mosd_learn33",
    "mosd_test24",
    "mosd_test55",
)


def angle_deg(a, b) -> float:
    a, b = np.asarray(a, float), np.asarray(b, float)
    c = a @ b / np.linalg.norm(a) / np.linalg.norm(b)
    return float(np.degrees(np.arccos(np.clip(c, -1.0, 1.0))))


def timed(fn, repeat: int):
    times, out = [], None
    for _ in range(repeat):
        t = time.process_time()
        out = fn()
        times.append(time.process_time() - t)
    return out, float(np.median(times))


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeat", type=int, default=3)
    ap.add_argument("--seven-step", type=int, default=50, help="every Nth 7-Scenes frame index")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    if not SCENES.is_dir():
        print(json.dumps({"skipped": f"no scenes under {SCENES}"}))
        return 0
    lines = []
    for name in FRAMES:
        folder = SCENES / name
        man = yaml.safe_load((folder / "scene.yaml").read_text())
        cloud = read_cloud(folder / next(f["path"] for f in man["files"] if f["role"] == "cloud"))
        valid = np.isfinite(cloud.points).all(axis=1)
        (vec, src, _), cpu = timed(
            partial(resolve_up_info, cloud.points, valid, up="auto", frame="camera_optical"),
            args.repeat,
        )
        lines.append(
            {
                "scene": name,
                "source": src,
                "cpu_s": round(cpu, 4),
                "angle_deg": round(angle_deg(vec, man["up_direction"]["vector"]), 3),
            }
        )
    seven = SCENES / "sevenscenes_redkitchen"
    tmp = tempfile.mkdtemp()
    if seven.is_dir():
        man = yaml.safe_load((seven / "scene.yaml").read_text())
        gravity = man["up_direction"]["vector_world"]
        for i in range(0, 500, args.seven_step):
            if not (seven / f"frame-{i:06d}.depth.png").exists():
                continue
            folder = seven_frame(f"{i:06d}", Path(tmp) / f"seven_{i:06d}")
            scene = load_scene(folder, up=[0, 0, 1])  # given: the load estimates nothing
            pose = np.loadtxt(seven / f"frame-{i:06d}.pose.txt")[None]
            (vec, src, _), cpu = timed(
                partial(resolve_up_info, scene.points, scene.valid, camera_poses=pose), args.repeat
            )
            lines.append(
                {
                    "scene": f"seven_{i:06d}",
                    "source": src,
                    "cpu_s": round(cpu, 4),
                    "angle_deg": round(angle_deg(vec, gravity), 3),
                }
            )
    out = open(args.out, "a") if args.out else None
    for line in lines:
        text = json.dumps({"bench": "up", **line})
        print(text)
        if out:
            out.write(text + "\n")
    ang = [x["angle_deg"] for x in lines]
    cpu = [x["cpu_s"] for x in lines]
    text = json.dumps(
        {
            "bench": "up",
            "summary": True,
            "n": len(lines),
            "angle_deg_max": max(ang),
            "angle_deg_mean": round(float(np.mean(ang)), 3),
            "cpu_s_max": max(cpu),
            "cpu_s_mean": round(float(np.mean(cpu)), 4),
        }
    )
    print(text)
    if out:
        out.write(text + "\n")
    return 0


if __name__ == "__main__":
    sys.exit(main())
