"""Generate every built-in synthetic scene and print its points per ground-truth part.

Usage: ``python examples/synthetic_scenes.py [--views N] [--width W --height H] [--seed S]
[--save DIR]``. Prints a table per scene on stdout, then one JSON line per scene with the
generation time (wall clock; noisy on a shared machine).
"""

from __future__ import annotations

import argparse
import json
import time

import numpy as np
from afford.geometry.synthetic import SCENES, make_scene, save_scene


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--views", type=int, default=3)
    ap.add_argument("--width", type=int, default=640)
    ap.add_argument("--height", type=int, default=480)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--save", default=None, help="write each scene to DIR/<name>/")
    args = ap.parse_args()
    timings = []
    for name in SCENES:
        t0 = time.perf_counter()
        synth = make_scene(
            name, n_views=args.views, width=args.width, height=args.height, seed=args.seed
        )
        seconds = time.perf_counter() - t0
        s = synth.scene
        flying = int(np.count_nonzero(s.valid & (synth.labels < 0)))
        print(f"\n{name}: {s.n_points} points, {s.n_valid} valid, {flying} flying, {seconds:.2f} s")
        print(f"  {'part':18s} {'type':8s} {'points':>8s}  {'vox@1cm':>7s}  parameters")
        for i, (part, prim) in enumerate(zip(synth.parts, synth.primitives, strict=True)):
            pts = s.points[synth.labels == i]
            vox = len(np.unique(np.floor(pts / 0.01).astype(np.int64), axis=0))
            if prim.type == "plane":
                what = f"normal={np.round(prim.normal, 2).tolist()} area={prim.area:.3f} m2"
            elif prim.type == "cylinder":
                what = f"r={prim.radius:.3f} m length={prim.length:.2f} m"
            else:
                what = f"r={prim.radius:.3f} m"
            print(f"  {part:18s} {prim.type:8s} {prim.n_points:8d}  {vox:7d}  {what}")
        if args.save:
            save_scene(synth, f"{args.save}/{name}")
        timings.append(
            {"scene": name, "n_views": args.views, "width": args.width, "height": args.height,
             "n_points": s.n_points, "n_valid": s.n_valid, "seconds": round(seconds, 3)}
        )  # fmt: skip
    print()
    for row in timings:
        print(json.dumps(row))


if __name__ == "__main__":
    main()
