"""The organised-frame (grid) path against the points path on the recorded frames (issue 14).

For each organised frame in ``../shared/scenes`` (skipped when absent) both paths run the
default command, ``afford extract FRAME --rules rules/whole_body.aff`` with ``--path grid`` or
``--path points``, each in a fresh process, and one JSON line per frame compares them:

- ``cpu_s`` / ``wall_s`` per path (user + system time of the child; wall on a shared machine);
- ``primitives`` by type per path;
- ``points_in_grid`` / ``grid_in_points``: share of one path's labelled points whose primitive
  lies at least half in one primitive of the same type of the other path (pieces joined count
  as found; what one path does not find at all does not);
- ``matched``: primitives of the points path for which the grid path has one of the same type
  with point IoU >= 0.5 (``matched_points_share``: their share of the points path's labelled
  points), and for those the normal angle (planes, deg) and radius difference (cylinders, m);
- ``floor_tilt_deg``: angle from up of the largest plane whose normal is within 30° of up
  (floor or table), per path;
- ``hypotheses`` per affordance, per path;
- ``labelled_share``: fraction of the valid points labelled, per path;
- mOSD frames: ``gt_weighted_overlap`` / ``gt_objects_overlap`` of the primitive labels against
  the ground-truth parts (`afford.geometry.segment.metrics`, table parts pooled).

``"split"``: the grid path's defaults were tuned on mosd_learn0, mosd_learn33 and pcl_office1
(``tune``); the other frames are held out. Run:
``.venv/bin/python bench/organised.py [--frames a,b,/path/to/frame] [--out FILE.jsonl]
[--clutter]`` (``--clutter``: the grid path's clutter pass too, the command's default since
session 9; without it the grid path runs with ``--no-clutter``); a
frame with a ``/`` is a folder path, e.g. one 7-Scenes frame (its depth, colour and pose files
and ``camera-intrinsics.txt`` linked into a folder of its own, so that it loads as one frame).
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
from collections import Counter
from pathlib import Path

import numpy as np
from frame_speed import FRAMES, ROOT, SCENES, timed  # bench/ is on sys.path when run

TUNE = {"mosd_learn0", "mosd_learn33", "pcl_office1"}
AFFORD = str(ROOT / ".venv" / "bin" / "afford")


def run_path(frame: Path, path: str, tmp: Path, extra: tuple[str, ...] = ()) -> dict:
    """One fresh ``afford extract`` with ``--path`` (and ``extra`` flags): times, JSON
    document and labels."""
    out, lab = tmp / f"{frame.name}-{path}.json", tmp / f"{frame.name}-{path}.npy"
    cmd = [AFFORD, "extract", str(frame), "--rules", "rules/whole_body.aff", "--json", str(out),
           "--labels", str(lab), "--path", path, "-q", *extra]  # fmt: skip
    wall, cpu, proc = timed(cmd)
    if proc.returncode != 0:
        return {"error": proc.stderr[-400:]}
    return {"cpu_s": cpu, "wall_s": wall, "doc": json.loads(out.read_text()),
            "labels": np.load(lab)}  # fmt: skip


def _normal(p: dict) -> np.ndarray:
    return np.asarray(p["params"]["normal"], dtype=float)


def floor_tilt_deg(doc: dict) -> float | None:
    """Angle (deg) from up of the largest plane within 30° of up."""
    up = np.asarray(doc["up"], dtype=float)
    best = None
    for p in doc["primitives"]:
        if p["type"] == "plane" and abs(_normal(p) @ up) >= np.cos(np.deg2rad(30)):
            if best is None or p["n_points"] > best["n_points"]:
                best = p
    if best is None:
        return None
    return float(np.rad2deg(np.arccos(min(1.0, abs(_normal(best) @ up)))))


def match(points: dict, grid: dict) -> dict:
    """Points-path primitives matched by a grid primitive of the same type, IoU >= 0.5."""
    la, lb = points["labels"], grid["labels"]
    pa, pb = points["doc"]["primitives"], grid["doc"]["primitives"]
    ok = (la >= 0) & (lb >= 0)
    pair = Counter(zip(la[ok].tolist(), lb[ok].tolist(), strict=True))
    size_a = np.bincount(la[la >= 0], minlength=len(pa))
    size_b = np.bincount(lb[lb >= 0], minlength=len(pb))
    angles, radii, matched, matched_pts = [], [], 0, 0
    for i, p in enumerate(pa):
        best, best_iou = None, 0.0
        for (a, b), n in pair.items():
            if a != i or pb[b]["type"] != p["type"]:
                continue
            iou = n / (size_a[a] + size_b[b] - n)
            if iou > best_iou:
                best, best_iou = b, iou
        if best is None or best_iou < 0.5:
            continue
        matched += 1
        matched_pts += int(size_a[i])
        q = pb[best]
        if p["type"] == "plane":
            c = abs(float(_normal(p) @ _normal(q)))
            angles.append(float(np.rad2deg(np.arccos(min(1.0, c)))))
        elif p["type"] == "cylinder":
            radii.append(abs(p["params"]["radius"] - q["params"]["radius"]))
    total = int((la >= 0).sum())
    return {
        "points_in_grid": _contained(la, lb, pa, pb),
        "grid_in_points": _contained(lb, la, pb, pa),
        "matched": matched,
        "of": len(pa),
        "matched_points_share": round(matched_pts / max(total, 1), 4),
        "normal_angle_deg": {"median": _r(np.median(angles)), "max": _r(np.max(angles))}
        if angles else None,
        "radius_diff_m": {"median": _r(np.median(radii)), "max": _r(np.max(radii))}
        if radii else None,
    }  # fmt: skip


def _contained(la: np.ndarray, lb: np.ndarray, pa: list, pb: list) -> float:
    """Share of the points labelled by path A whose primitive has at least half of its points
    in one primitive of path B of the same type: A's pieces that B joined count as found (IoU
    does not: a wall that A splits into quantisation layers and B holds whole matches no piece
    at IoU >= 0.5), B's surfaces that A does not have at all do not."""
    ok = la >= 0
    if not ok.any():
        return 0.0
    found = 0
    for i, p in enumerate(pa):
        mine = lb[la == i]
        if not len(mine):
            continue
        ids, n = np.unique(mine[mine >= 0], return_counts=True)
        if len(ids) and n.max() >= 0.5 * len(mine) and pb[ids[n.argmax()]]["type"] == p["type"]:
            found += len(mine)
    return round(found / int(ok.sum()), 4)


def _r(x: float, nd: int = 4) -> float:
    return round(float(x), nd)


def gt_scores(frame: Path, labels: np.ndarray) -> dict | None:
    """Overlap of the primitive labels with mOSD's ground-truth parts (table pooled)."""
    from afford.geometry.io import load_scene
    from afford.geometry.segment.metrics import segmentation_scores

    scene = load_scene(frame)
    lab = scene.fields.get("label")
    if lab is None:
        return None
    parts = np.asarray(lab).astype(np.int64)
    parts = np.where((parts >= 1) & (parts <= 9), 0, parts)
    parts[np.asarray(lab) <= 0] = -1
    s = segmentation_scores(labels, parts)
    return {"weighted": _r(s.weighted_overlap), "objects": _r(s.objects_overlap)}


def summary(res: dict) -> dict:
    doc = res["doc"]
    kinds = Counter(p["type"] for p in doc["primitives"])
    hyp = Counter(h["affordance"] for h in doc["hypotheses"])
    n_valid = doc["input"]["n_valid"]
    return {
        "cpu_s": _r(res["cpu_s"], 3),
        "wall_s": _r(res["wall_s"], 3),
        "primitives": dict(sorted(kinds.items())),
        "floor_tilt_deg": None if floor_tilt_deg(doc) is None else _r(floor_tilt_deg(doc), 3),
        "hypotheses": dict(sorted(hyp.items())),
        "labelled_share": _r((res["labels"] >= 0).sum() / max(n_valid, 1)),
        "timings_s": {k: _r(v, 3) for k, v in doc["timings_s"].items()},
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", default=",".join(FRAMES))
    ap.add_argument("--out", type=Path, default=None, help="also append the lines to this file")
    ap.add_argument("--clutter", action="store_true", help="run the grid path with --clutter")
    args = ap.parse_args()
    if not SCENES.is_dir():
        print(json.dumps({"skipped": f"not found: {SCENES}"}))
        return
    with tempfile.TemporaryDirectory() as tmpdir:
        for name in args.frames.split(","):
            frame = Path(name) if "/" in name else SCENES / name
            if not frame.is_dir():
                print(json.dumps({"frame": name, "skipped": "not found"}))
                continue
            extra = ("--clutter",) if args.clutter else ("--no-clutter",)
            grid = run_path(frame, "grid", Path(tmpdir), extra)  # interleaved: same load
            points = run_path(frame, "points", Path(tmpdir))
            row: dict = {"bench": "organised", "frame": name, "clutter": args.clutter,
                         "split": "tune" if name in TUNE else "held_out"}  # fmt: skip
            if "error" in grid or "error" in points:
                row["error"] = {"grid": grid.get("error"), "points": points.get("error")}
            else:
                row["grid"], row["points"] = summary(grid), summary(points)
                row["match"] = match(points, grid)
                for key, res in (("grid", grid), ("points", points)):
                    gt = gt_scores(frame, res["labels"])
                    if gt is not None:
                        row[key]["gt_overlap"] = gt
            line = json.dumps(row)
            print(line, flush=True)
            if args.out is not None:
                with args.out.open("a") as fh:
                    fh.write(line + "\n")


if __name__ == "__main__":
    sys.exit(main())
