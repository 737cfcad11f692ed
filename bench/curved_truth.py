"""Curved primitives of the recorded frames against an annotation by eye (issue 14).

``bench/data/curved_truth.yaml`` lists, per recorded organised frame, the curved objects a
person sees in it (mugs, tins, bottles, casters, the tunnel's wall) as pixel boxes with a kind
and a range of radii, and the places where a curved fit is neither right nor wrong (a lamp
shade, a jug, a chair's cushions). This bench runs ``afford extract FRAME --labels`` once per
path in a fresh process and scores every cylinder and sphere it returns:

- its *home* is the smallest box holding >= 60 % of its pixels; none: **false** (curved where
  everything is flat);
- an ``ambiguous`` home: not counted;
- else **true** when the kind matches (``curved`` takes either) and the radius is in the
  object's range, **false** otherwise (``wrong kind`` / ``radius``);
- an object is **found** when at least one true fit has it as home; objects with fewer than
  300 valid depth pixels in their box are ``unseen`` and left out of recall.

One JSON line per frame and path (``true``, ``false``, ``pieces`` = true fits beyond the first
per object, ``found`` / ``objects``, and every fit's verdict), then a summary line per path and
split: ``held_out`` frames (the file's ``held_out`` list) were annotated after the tuning they
check, ``dev`` the others. A name in the file's ``sources`` is one cloud file of a scene handed
over alone (copied into a folder without its manifest, so that up is estimated).
Planes are not judged here (the mOSD frames' per-point ground truth judges them:
``bench/organised.py``). Run:
``.venv/bin/python bench/curved_truth.py [--paths "points;grid --clutter"] [--frames a,b]
[--truth FILE] [--afford PATH] [--out FILE.jsonl]``
"""

from __future__ import annotations

import argparse
import json
import shlex
import shutil
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np
import yaml
from frame_speed import ROOT, SCENES, seven_frame  # bench/ is on sys.path when run

SHARE = 0.6
MIN_VALID = 300


def frame_folder(name: str, tmp: Path, sources: dict[str, str]) -> Path:
    """The scene folder of a frame name; ``seven_NNNNNN`` is one 7-Scenes frame linked into a
    folder of its own (depth, colour, pose and intrinsics) so that it loads as one frame; a
    name in ``sources`` is that file of a scene, copied alone into a folder (no manifest)."""
    if name in sources:
        out = tmp / name
        out.mkdir(exist_ok=True)
        return Path(shutil.copy(SCENES / sources[name], out))
    if not name.startswith("seven_"):
        return SCENES / name
    return seven_frame(name.split("_", 1)[1], tmp / name)


def judge(prim: dict, mask: np.ndarray, objects: list[dict]) -> tuple[str, str | None, str]:
    """(verdict, home object name, reason) of one curved primitive's pixel mask."""
    ys, xs = np.nonzero(mask)
    best = None
    for obj in objects:
        x0, y0, x1, y1 = obj["box"]
        inside = np.count_nonzero((xs >= x0) & (xs <= x1) & (ys >= y0) & (ys <= y1))
        area = (x1 - x0 + 1) * (y1 - y0 + 1)
        if len(xs) and inside >= SHARE * len(xs) and (best is None or area < best[0]):
            best = (area, obj)
    if best is None:
        return "false", None, "outside every curved object"
    obj = best[1]
    if obj["kind"] == "ambiguous":
        return "ignored", obj["name"], "ambiguous"
    if obj["kind"] != "curved" and obj["kind"] != prim["type"]:
        return "false", obj["name"], f"wrong kind ({prim['type']} on a {obj['kind']})"
    lo, hi = obj.get("radius_m", (0.0, float("inf")))
    r = prim["params"]["radius"]
    if not lo <= r <= hi:
        return "false", obj["name"], f"radius {r:.3f} m outside [{lo}, {hi}]"
    return "true", obj["name"], "ok"


def score(doc: dict, labels: np.ndarray, valid: np.ndarray, objects: list[dict]) -> dict:
    lab = labels.reshape(480, 640)
    fits, found = [], {}
    for p in doc["primitives"]:
        if p["type"] == "plane":
            continue
        verdict, home, why = judge(p, lab == p["id"], objects)
        radius = round(p["params"]["radius"], 4)
        fits.append(
            {
                "id": p["id"],
                "type": p["type"],
                "radius_m": radius,
                "n_points": p["n_points"],
                "verdict": verdict,
                "home": home,
                "why": why,
            }
        )
        if verdict == "true":
            found[home] = found.get(home, 0) + 1
    seen = []
    for obj in objects:
        if obj["kind"] == "ambiguous":
            continue
        x0, y0, x1, y1 = obj["box"]
        if np.count_nonzero(valid[y0 : y1 + 1, x0 : x1 + 1]) >= MIN_VALID:
            seen.append(obj["name"])
    n_true = sum(f["verdict"] == "true" for f in fits)
    return {
        "true": n_true,
        "false": sum(f["verdict"] == "false" for f in fits),
        "ignored": sum(f["verdict"] == "ignored" for f in fits),
        "pieces": n_true - len(found),
        "found": sum(name in found for name in seen),
        "objects": len(seen),
        "missed": [name for name in seen if name not in found],
        "fits": fits,
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--truth", default=str(ROOT / "bench" / "data" / "curved_truth.yaml"))
    ap.add_argument(
        "--paths",
        default="--path points;--path grid --clutter",
        help="';'-separated afford extract flag sets, one per path scored; 'default': no "
        "flags (the installation's default path)",
    )
    ap.add_argument("--frames", default=None, help="comma-separated frame names (default: all)")
    ap.add_argument("--afford", default=str(ROOT / ".venv" / "bin" / "afford"))
    ap.add_argument("--rules", default="rules/whole_body.aff")
    ap.add_argument("--out", default=None)
    args = ap.parse_args()
    if not SCENES.is_dir():
        print(json.dumps({"skipped": f"no scenes under {SCENES}"}))
        return 0
    truth = yaml.safe_load(Path(args.truth).read_text())
    if truth.get("schema") != "afford.curved_truth/1":
        sys.exit(f"{args.truth}: schema must be afford.curved_truth/1")
    frames = truth["frames"]
    names = args.frames.split(",") if args.frames else list(frames)
    flag_sets = [s.strip() for s in args.paths.split(";") if s.strip()]
    held_out = set(truth.get("held_out") or ())
    totals = {
        (f, split): {"true": 0, "false": 0, "ignored": 0, "pieces": 0, "found": 0, "objects": 0}
        for f in flag_sets
        for split in ("dev", "held_out")
    }
    out = open(args.out, "a") if args.out else None
    with tempfile.TemporaryDirectory() as tmpdir:
        tmp = Path(tmpdir)
        for name in names:
            folder = frame_folder(name, tmp, truth.get("sources") or {})
            if not folder.exists():
                print(json.dumps({"frame": name, "skipped": "not found"}))
                continue
            for flags in flag_sets:
                js, lab = tmp / "out.json", tmp / "labels.npy"
                cmd = [
                    args.afford,
                    "extract",
                    str(folder),
                    "--rules",
                    args.rules,
                    "--json",
                    str(js),
                    "--labels",
                    str(lab),
                    "-q",
                    *([] if flags == "default" else shlex.split(flags)),
                ]
                proc = subprocess.run(cmd, capture_output=True, text=True, cwd=ROOT)
                if proc.returncode != 0:
                    line = {"frame": name, "flags": flags, "error": proc.stderr[-400:]}
                else:
                    labels = np.load(lab)
                    doc = json.loads(js.read_text())
                    valid = _valid_pixels(folder)
                    split = "held_out" if name in held_out else "dev"
                    line = {
                        "bench": "curved_truth",
                        "frame": name,
                        "split": split,
                        "flags": flags,
                        **score(doc, labels, valid, frames[name] or []),
                    }
                    for k in totals[flags, split]:
                        totals[flags, split][k] += line[k]
                text = json.dumps(line)
                print(text, flush=True)
                if out:
                    out.write(text + "\n")
        for (flags, split), t in totals.items():
            if not t["objects"] and not t["true"] + t["false"] + t["ignored"]:
                continue  # no frame of this split ran
            summary = {"bench": "curved_truth", "summary": True, "flags": flags, "split": split}
            text = json.dumps({**summary, **t})
            print(text)
            if out:
                out.write(text + "\n")
    return 0


def _valid_pixels(folder: Path) -> np.ndarray:
    """Pixels with a valid depth measurement (480 x 640 bool)."""
    from afford.geometry.io import load_scene

    return load_scene(folder).valid.reshape(480, 640)


if __name__ == "__main__":
    sys.exit(main())
