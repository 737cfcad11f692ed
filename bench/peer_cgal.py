"""afford against CGAL's Efficient RANSAC (Schnabel et al. 2007) on the same recorded clouds.

Issue 14's yardstick: on ~300 k-point indoor clouds, ``afford extract`` (a fresh process, the
command a user runs, start-up included) should be no slower than CGAL's Efficient RANSAC on the
same cloud in the same run (goal: a third of its time). CGAL is built here from Debian's
``libcgal-dev`` when it is installed (``bench/peers/cgal_efficient_ransac.cpp``, compiled with
g++ into ``build/peers/``); without it the script says so and times afford alone.

CGAL gets the same cloud afford reads — every valid point (``--voxel M`` thins it to an M grid
first) — with normals from open3d (radius 3 cm, oriented to the sensor), epsilon 1 cm, cluster
epsilon 3 cm, normal threshold 0.9, at least 200 points a shape. Its time counts the normals and
the detection, not reading or writing files.

Prints one JSON line per scene (``afford_s``, ``cgal_s``, ``ratio`` = afford / CGAL, shapes found
by each) and a summary line.
``--afford A,B`` runs each of several afford executables on every scene in turn (CGAL once per
scene), each line then also naming it. ``afford_cpu_s`` and ``cgal_cpu_s`` are CPU times
(afford's process; CGAL's normals and detector) and ``cpu_ratio`` their ratio: on a loaded
machine the wall ratio says little.
Run: ``.venv/bin/python bench/peer_cgal.py [--scenes a,b] [--rules F] [--afford A,B]``.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT.parent / "shared" / "scenes"
DEFAULT_SCENES = (
    "pcl_office1", "pcl_table_scene_mug", "mosd_test24", "cape_tunnel",
    "pcl_region_growing_rgb", "pcl_milk_cartoon_clorox",
)  # fmt: skip
SOURCE = ROOT / "bench" / "peers" / "cgal_efficient_ransac.cpp"
BINARY = ROOT / "build" / "peers" / "cgal_efficient_ransac"


def build_cgal() -> Path | None:
    """Compile the CGAL peer once (None when libcgal-dev or g++ is missing)."""
    if not Path("/usr/include/CGAL/Shape_detection/Efficient_RANSAC.h").is_file():
        return None
    compiler = shutil.which("g++")
    if compiler is None:
        return None
    if BINARY.is_file() and BINARY.stat().st_mtime > SOURCE.stat().st_mtime:
        return BINARY
    BINARY.parent.mkdir(parents=True, exist_ok=True)
    cmd = [compiler, "-O2", "-DNDEBUG", "-std=c++17", str(SOURCE), "-o", str(BINARY),
           "-lgmp", "-lmpfr"]  # fmt: skip
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        print(json.dumps({"cgal_build_error": proc.stderr[-2000:]}), file=sys.stderr)
        return None
    return BINARY


def run_cgal(binary: Path, points: np.ndarray, origin: np.ndarray, voxel_m: float) -> dict:
    import open3d as o3d

    t0, c0 = time.perf_counter(), time.process_time()
    cloud = o3d.geometry.PointCloud(o3d.utility.Vector3dVector(points.astype(np.float64)))
    if voxel_m > 0:
        cloud = cloud.voxel_down_sample(voxel_m)
    cloud.estimate_normals(o3d.geometry.KDTreeSearchParamHybrid(radius=0.03, max_nn=30))
    cloud.orient_normals_towards_camera_location(origin)
    normals_s, normals_cpu = time.perf_counter() - t0, time.process_time() - c0
    rows = np.hstack([np.asarray(cloud.points), np.asarray(cloud.normals)]).astype(np.float32)
    with tempfile.TemporaryDirectory() as tmp:
        src, dst = Path(tmp) / "in.bin", Path(tmp) / "out.bin"
        rows.tofile(src)
        before = resource.getrusage(resource.RUSAGE_CHILDREN)
        proc = subprocess.run(
            [str(binary), str(src), str(dst), "0.01", "0.03", "200", "0.9"],
            capture_output=True, text=True, check=True,
        )  # fmt: skip
        after = resource.getrusage(resource.RUSAGE_CHILDREN)
    found = json.loads(proc.stdout)
    found["normals_s"] = round(normals_s, 3)
    found["cgal_s"] = round(normals_s + found["detect_s"], 3)
    # CPU: the normals (all of open3d's threads) and the detector's process (reading its
    # input file included: a few ms)
    detect_cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    found["cgal_cpu_s"] = round(normals_cpu + detect_cpu, 3)
    return found


def run_afford(scene: Path, rules: Path, afford: list[str] | None = None) -> dict:
    """``afford extract SCENE --rules RULES --json -`` in a fresh process: wall time and the
    child's CPU time (user + system; steadier than the wall on a loaded machine). ``afford``:
    the command to run (default: this interpreter's ``-m afford``)."""
    cmd = afford or [sys.executable, "-m", "afford"]
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(
        [*cmd, "extract", str(scene), "--rules", str(rules), "--json", "-", "-q"],
        capture_output=True, text=True,
    )  # fmt: skip
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    if proc.returncode != 0:
        return {"afford_error": proc.stderr.strip()[-300:]}
    doc = json.loads(proc.stdout)
    kinds = [p["type"] for p in doc["primitives"]]
    return {
        "afford_s": round(wall, 3),
        "afford_cpu_s": round(cpu, 3),
        "afford_total_s": doc["timings_s"].get("total"),
        "afford_primitives": {k: kinds.count(k) for k in sorted(set(kinds))},
        "n_valid": doc["input"]["n_valid"],
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenes", default=",".join(DEFAULT_SCENES))
    ap.add_argument("--rules", type=Path, default=ROOT / "rules" / "table1.aff")
    ap.add_argument("--voxel", type=float, default=0.0, help="thin CGAL's input to a grid, m")
    ap.add_argument("--afford", default=None,
                    help="comma-separated afford executables, each run on every scene in turn "
                         "(before/after under one load); default: python -m afford")  # fmt: skip
    args = ap.parse_args()
    affords = [[a] for a in args.afford.split(",")] if args.afford else [None]
    if not SCENES.is_dir():
        print(json.dumps({"skipped": f"no recorded scenes at {SCENES}"}))
        return 0
    from afford.geometry.io import load_scene

    binary = build_cgal()
    if binary is None:
        print(json.dumps({"cgal": "not built: install Debian's libcgal-dev (and g++)"}))
    ratios: dict[str, list[float]] = {}
    for name in args.scenes.split(","):
        folder = SCENES / name
        cgal: dict = {}
        if binary is not None:
            scene = load_scene(folder)
            points = scene.points[scene.valid]
            origins = scene.viewpoints()
            origin = np.asarray(origins[0] if len(origins) else np.zeros(3), dtype=float)
            cgal = run_cgal(binary, points, origin, args.voxel)
        for afford in affords:
            label = afford[0] if afford else "python -m afford"
            line: dict = {"bench": "peer_cgal", "scene": name, "afford": label,
                          "load_avg_1min": round(os.getloadavg()[0], 2)}  # fmt: skip
            line.update(run_afford(folder, args.rules, afford))
            line.update(cgal)
            if cgal and "afford_s" in line:
                line["ratio"] = round(line["afford_s"] / line["cgal_s"], 2)
                line["cpu_ratio"] = round(line["afford_cpu_s"] / line["cgal_cpu_s"], 2)
                ratios.setdefault(label, []).append(line["ratio"])
            print(json.dumps(line), flush=True)
    for label, found in ratios.items():
        print(json.dumps({"bench": "peer_cgal", "summary": True, "afford": label,
                          "ratio_min": min(found), "ratio_max": max(found),
                          "target": "<= 1 (goal 0.33)"}))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
