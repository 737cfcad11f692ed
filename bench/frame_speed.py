"""Wall time of one recorded 640×480 frame, end to end, in a fresh process (issue 14).

Issue 14's target: ``afford extract FRAME --rules rules/whole_body.aff --json -`` on one
recorded Kinect-class frame takes at most 1 s wall (goal 0.2 s) on a 2-core machine, start-up
included. For each frame in ``../shared/scenes`` (skipped when absent) this runs that command
in a fresh process and prints one JSON line: ``wall_s`` (what the user waits), ``cpu_s`` (user
+ system time of the child, steadier than the wall on a loaded machine), the ``timings_s``
breakdown the command reports, ``unaccounted_s`` (the wall time outside ``timings_s["total"]``:
process exit, the JSON text, the pipe) and the primitives found. ``afford --version`` is timed first
as the floor (interpreter start-up and the CLI import). One untimed run of each variant first
writes the modules' bytecode (the children run without PYTHONDONTWRITEBYTECODE, `CHILD_ENV`).

``--afford A,B`` times several installations interleaved (each frame by each in turn), for a
before/after comparison under the same load; ratios ``wall_s``/``cpu_s`` against the first are
printed in a summary line per installation.
``--path grid,points`` times the organised-frame path against the points path likewise (since
session 9 ``afford extract --path grid`` runs the clutter stages too, as the default does; an
``--afford`` wrapper adding ``--no-clutter`` times the bare grid).
``--as-user`` times the frames as a user hands them over instead: each cloud file copied alone
into a temporary folder (no manifest beside it, so up is estimated from the cloud), and three
single 7-Scenes RGB-D frames (depth, colour, pose and intrinsics linked into a folder each).
Run: ``.venv/bin/python bench/frame_speed.py [--frames a,b] [--afford .venv/bin/afford,...]
[--path grid,points] [--as-user]``.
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

import yaml

ROOT = Path(__file__).resolve().parents[1]
SCENES = ROOT.parent / "shared" / "scenes"
FRAMES = (
    "pcl_office1", "cape_tunnel", "pcl_table_scene_mug", "mosd_learn0", "mosd_learn33",
    "mosd_test24", "mosd_test55", "pcl_milk_cartoon_clorox", "pcl_region_growing_rgb",
)  # fmt: skip
SEVEN_FRAMES = ("000000", "000200", "000400")  # the frames bench/curved_truth.py annotates


#: The children's environment: bytecode written and read as on an installed machine. With
#: PYTHONDONTWRITEBYTECODE set (some sandboxes set it) an editable install compiles every
#: afford module from source in every process: 0.35-0.4 s CPU of a fresh frame (session 6).
CHILD_ENV = {k: v for k, v in os.environ.items() if k != "PYTHONDONTWRITEBYTECODE"}


def timed(cmd: list[str]) -> tuple[float, float, subprocess.CompletedProcess]:
    """Wall and child CPU seconds of one run of ``cmd`` (in `CHILD_ENV`)."""
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT, env=CHILD_ENV)
    wall = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)
    return wall, cpu, proc


def run_frame(afford: str, frame: Path, rules: Path, path: str | None = None) -> dict:
    """One fresh ``afford extract`` of ``frame``: wall, CPU, stage timings, primitive counts."""
    extra = [] if path is None else ["--path", path]
    cmd = [afford, "extract", str(frame), "--rules", str(rules), "--json", "-", *extra]
    wall, cpu, proc = timed(cmd)
    name = frame.name if frame.is_dir() else frame.parent.name  # a file: its folder's name
    row: dict = {"frame": name, "afford": afford, "wall_s": round(wall, 3), "cpu_s": round(cpu, 3)}
    if path is not None:
        row["path"] = path
    if proc.returncode != 0:
        row["error"] = proc.stderr[-500:]
        return row
    doc = json.loads(proc.stdout)
    row["timings_s"] = {k: round(float(v), 3) for k, v in doc.get("timings_s", {}).items()}
    if "total" in row["timings_s"]:  # what timings_s does not account for (exit, JSON text)
        row["unaccounted_s"] = round(wall - row["timings_s"]["total"], 3)
    kinds = [p.get("type", p.get("shape")) for p in doc.get("primitives", [])]
    row["primitives"] = {k: kinds.count(k) for k in sorted(set(map(str, kinds)))}
    row["hypotheses"] = len(doc.get("hypotheses", []))
    return row


def seven_frame(idx: str, folder: Path) -> Path:
    """One 7-Scenes kitchen frame (``idx`` as in its file names, e.g. ``"000200"``) as a folder
    of its own: its depth, colour and pose files and the intrinsics linked into ``folder``, so
    that it loads as one RGB-D frame."""
    seven = SCENES / "sevenscenes_redkitchen"
    folder.mkdir(parents=True, exist_ok=True)
    for f in [*seven.glob(f"frame-{idx}.*"), seven / "camera-intrinsics.txt"]:
        link = folder / f.name
        if not link.exists():
            link.symlink_to(f)
    return folder


def user_shaped(frames: list[Path], tmp: Path) -> list[Path]:
    """Each manifest frame's cloud file copied alone into a folder of ``tmp`` (the loader then
    finds no manifest: no up, no frame name), then single 7-Scenes frames (every file of one
    frame linked into a folder)."""
    out = []
    for frame in frames:
        manifest = yaml.safe_load((frame / "scene.yaml").read_text())
        cloud = next((f["path"] for f in manifest["files"] if f["role"] == "cloud"), None)
        if cloud is None:
            continue
        folder = tmp / frame.name
        folder.mkdir()
        out.append(Path(shutil.copy(frame / cloud, folder)))
    seven = SCENES / "sevenscenes_redkitchen"
    for idx in SEVEN_FRAMES if seven.is_dir() else ():
        out.append(seven_frame(idx, tmp / f"sevenscenes_{idx}"))
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--frames", default=",".join(FRAMES))
    parser.add_argument("--afford", default=str(ROOT / ".venv" / "bin" / "afford"),
                        help="comma-separated afford executables, timed interleaved")  # fmt: skip
    parser.add_argument("--rules", default=str(ROOT / "rules" / "whole_body.aff"))
    parser.add_argument("--repeat", type=int, default=1)
    parser.add_argument("--path", default=None,
                        help="comma-separated afford extract --path values (grid, points, auto), "
                        "each timed with every executable, interleaved; default: the command's "
                        "own default")  # fmt: skip
    parser.add_argument("--as-user", action="store_true",
                        help="the frames as users hand them: cloud files without their manifest, "
                        "and single 7-Scenes RGB-D frames")  # fmt: skip
    args = parser.parse_args()
    paths = [None] if args.path is None else args.path.split(",")
    variants = [(a, p) for a in args.afford.split(",") for p in paths]
    affords = [a if p is None else f"{a} --path {p}" for a, p in variants]
    frames = [SCENES / f for f in args.frames.split(",") if (SCENES / f).is_dir()]
    if frames and args.as_user:
        frames = user_shaped(frames, Path(tempfile.mkdtemp(prefix="frame_speed-")))
    if not frames:
        print(json.dumps({"skipped": f"no frames under {SCENES}"}))
        return 0
    load = os.getloadavg()[0]
    rows: dict[str, list[dict]] = {a: [] for a in affords}
    for exe, path in variants:  # untimed: writes the bytecode of every module the run imports
        run_frame(exe, frames[0], Path(args.rules), path)
    for a in dict.fromkeys(a for a, _ in variants):
        wall, cpu, _ = timed([a, "--version"])
        print(json.dumps({"floor": "afford --version", "afford": a, "wall_s": round(wall, 3),
                          "cpu_s": round(cpu, 3)}), flush=True)  # fmt: skip
    for _ in range(args.repeat):
        for frame in frames:
            for a, (exe, path) in zip(affords, variants, strict=True):
                row = run_frame(exe, frame, Path(args.rules), path)
                rows[a].append(row)
                print(json.dumps(row), flush=True)
    base = rows[affords[0]]
    for a in affords:
        pairs = zip(rows[a], base, strict=True)
        ok = [(r, b) for r, b in pairs if "error" not in r and "error" not in b]
        summary = {
            "summary": a,
            "frames": len(rows[a]),
            "wall_s_mean": round(sum(r["wall_s"] for r in rows[a]) / len(rows[a]), 3),
            "cpu_s_mean": round(sum(r["cpu_s"] for r in rows[a]) / len(rows[a]), 3),
            "wall_ratio_to_first": round(
                sum(r["wall_s"] for r, _ in ok) / max(sum(b["wall_s"] for _, b in ok), 1e-9), 3
            ),
            "cpu_ratio_to_first": round(
                sum(r["cpu_s"] for r, _ in ok) / max(sum(b["cpu_s"] for _, b in ok), 1e-9), 3
            ),
            "load_avg_1min_at_start": round(load, 2),
        }
        print(json.dumps(summary), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
