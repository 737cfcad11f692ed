"""CPU time of the grid path's stages on the recorded frames, fresh processes (issue 14).

Issue 14's target for the grid stages (``cells`` … ``attachment`` of ``timings_s``): at most
0.35 s on each of the 9 organised frames `bench/frame_speed.py` runs. ``timings_s`` holds wall
seconds, which a loaded machine inflates; here each frame runs in a fresh process (``afford
extract FRAME --rules rules/table1.aff --path grid`` as `afford.extract.run_extract` does it)
with the pipeline's stage clock switched to the process CPU time, and one JSON line is printed
per run: the CPU seconds of each stage and their sum (``stages``). ``--python A,B`` runs
several installations interleaved (each frame by each in turn), for a before/after under the
same load; a summary line per installation gives the best of the runs per frame.
Run: ``.venv/bin/python bench/grid_stages.py [--python A,B] [--frames a,b] [--repeat 3]``.
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys

from frame_speed import CHILD_ENV, FRAMES, ROOT, SCENES  # the same 9 frames, same child env

STAGES = ("cells", "cylinders", "grow", "pixels", "rims", "properties", "attachment")


def _child(frame: str) -> None:
    """One extract of ``frame`` with the stage clock on CPU time; prints the stages."""
    import time
    import types

    import afford.geometry.organised.pipeline as pipeline
    from afford.extract import run_extract

    pipeline.time = types.SimpleNamespace(perf_counter=time.process_time)  # type: ignore[assignment]
    res = run_extract(
        SCENES / frame,
        rules=ROOT / "rules" / "table1.aff",
        params={"path": "grid", "grid_clutter": False},
    )
    t = res.extraction.timings_s
    row = {k: round(float(t.get(k, 0.0)), 4) for k in STAGES}
    row["stages"] = round(sum(row.values()), 4)
    print(json.dumps(row))


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--python", default=sys.executable,
                        help="comma-separated Python executables, timed interleaved")  # fmt: skip
    parser.add_argument("--frames", default=",".join(FRAMES))
    parser.add_argument("--repeat", type=int, default=3)
    parser.add_argument("--child", default=None, help=argparse.SUPPRESS)
    args = parser.parse_args()
    if args.child:
        _child(args.child)
        return 0
    frames = [f for f in args.frames.split(",") if (SCENES / f).is_dir()]
    if not frames:
        print(json.dumps({"skipped": f"no frames under {SCENES}"}))
        return 0
    pythons = args.python.split(",")
    load = os.getloadavg()[0]
    best: dict[str, dict[str, float]] = {p: {} for p in pythons}
    for py in pythons:  # untimed: bytecode written
        subprocess.run([py, __file__, "--child", frames[0]], capture_output=True, env=CHILD_ENV)
    for _ in range(args.repeat):
        for frame in frames:
            for py in pythons:
                proc = subprocess.run([py, __file__, "--child", frame], capture_output=True,
                                      text=True, cwd=ROOT, env=CHILD_ENV)  # fmt: skip
                if proc.returncode != 0:
                    print(json.dumps({"frame": frame, "python": py, "error": proc.stderr[-300:]}))
                    continue
                row = {"frame": frame, "python": py, **json.loads(proc.stdout.splitlines()[-1])}
                print(json.dumps(row), flush=True)
                best[py][frame] = min(best[py].get(frame, float("inf")), row["stages"])
    for py in pythons:
        got = best[py]
        print(json.dumps({"summary": py, "best_stages_s": got, "worst_frame_s": max(got.values()),
                          "load_start": round(load, 2)}))  # fmt: skip
    return 0


if __name__ == "__main__":
    sys.exit(main())
