"""CPU of the grid path's clutter stages, in process, and what they find (issue 14).

For each organised frame (``bench/frame_speed.py``'s nine and any folder given with a ``/``)
this runs ``run_extract(FRAME, params={"path": "grid", "grid_clutter": True})`` (or the points
path with ``--path points``) in this process, with the pipeline's stage clock switched to
process CPU time (``time.process_time``, so the ``residual`` / ``thin`` figures are CPU
seconds, steadier than wall on a loaded machine), and prints one JSON line per frame: the
stages' CPU (``residual``, ``thin``, ``rt`` their sum), the run's CPU, primitives by type,
the labelled share of the valid points, mOSD's ground-truth overlaps (as `bench/organised.py`
computes them), the radius and size of every curved primitive, and with ``--ref TAG`` the
share of the reference run's cylinders and spheres that this run has too (at least half of
their points in one primitive of the same type: ``ref_curved_found`` = [found, of, missed])
and the reverse (``mine_curved_in_ref``). Labels are kept in ``--keep DIR`` under ``--tag``.

Run from a checkout: ``.venv/bin/python bench/clutter_stages.py --tag points --path points``,
then ``.venv/bin/python bench/clutter_stages.py --tag grid --ref points``; for a before/after,
the same with the other checkout's interpreter and ``--keep`` (PYTHONPATH unchanged).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import types
from collections import Counter
from pathlib import Path

import numpy as np
from frame_speed import FRAMES, SCENES  # bench/ is on sys.path when run
from organised import gt_scores


def _cover(la, ta, lb, tb) -> list:
    """[found, of, missed]: curved primitives of labels ``la`` (types ``ta``) with at least half
    of their points in one primitive of the same type of ``lb`` / ``tb``."""
    hit, tot, miss = 0, 0, []
    for i, t in enumerate(ta):
        if t == "plane":
            continue
        m = lb[la == i]
        tot += 1
        ids, n = np.unique(m[m >= 0], return_counts=True)
        if len(ids) and n.max() >= 0.5 * len(m) and tb[ids[n.argmax()]] == t:
            hit += 1
        else:
            miss.append((t, len(m)))
    return [hit, tot, miss]


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--frames", default=",".join(FRAMES))
    ap.add_argument("--path", default="grid", choices=("grid", "points"))
    ap.add_argument("--tag", default="run")
    ap.add_argument("--ref", default=None, help="tag of an earlier run to compare curved with")
    ap.add_argument("--keep", type=Path, default=Path("/tmp/clutter_stages"))
    args = ap.parse_args()
    from afford.extract import run_extract
    from afford.geometry.organised import pipeline

    pipeline.time = types.SimpleNamespace(perf_counter=time.process_time)  # type: ignore[assignment]
    args.keep.mkdir(parents=True, exist_ok=True)
    for name in args.frames.split(","):
        frame = Path(name) if "/" in name else SCENES / name
        if not frame.is_dir():
            print(json.dumps({"frame": name, "skipped": "not found"}))
            continue
        params = {"path": args.path}
        if args.path == "grid":
            params["grid_clutter"] = True
        c0 = time.process_time()
        r = run_extract(frame, params=params)
        cpu = time.process_time() - c0
        t = r.timings_s
        types_ = [p.type for p in r.primitives]
        row: dict = {
            "bench": "clutter_stages", "tag": args.tag, "frame": frame.name, "cpu": round(cpu, 3),
            "residual": round(t.get("residual", 0.0), 3), "thin": round(t.get("thin", 0.0), 3),
            "rt": round(t.get("residual", 0.0) + t.get("thin", 0.0), 3),
            "prims": dict(sorted(Counter(types_).items())),
            "lab": round(float(((r.labels >= 0) & r.scene.valid).sum() / r.scene.n_valid), 4),
        }  # fmt: skip
        gt = gt_scores(frame, r.labels)
        if gt is not None:
            row["gt"] = gt
        row["curved"] = [(p.type, round(p.radius, 3), p.n_points) for p in r.primitives
                         if p.type != "plane"]  # fmt: skip
        np.save(args.keep / f"lab-{args.tag}-{frame.name}.npy", r.labels)
        (args.keep / f"typ-{args.tag}-{frame.name}.json").write_text(json.dumps(types_))
        if args.ref:
            la = np.load(args.keep / f"lab-{args.ref}-{frame.name}.npy")
            ta = json.loads((args.keep / f"typ-{args.ref}-{frame.name}.json").read_text())
            row["ref_curved_found"] = _cover(la, ta, r.labels, types_)
            row["mine_curved_in_ref"] = _cover(r.labels, types_, la, ta)
        print(json.dumps(row), flush=True)
    return 0


if __name__ == "__main__":
    sys.exit(main())
