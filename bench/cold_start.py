"""The fixed cost of a fresh ``afford`` process (issue 14), installations timed interleaved.

Issue 14's targets: ``afford rules check FILE`` within 1.5x the time of ``afford --version``;
of one recorded frame's ``afford extract FRAME --rules R --path grid``, the part that is not
the grid stages (interpreter, imports, argument checks, the rule file, the scene's load: the
``startup``, ``setup``, ``load`` and ``prepare`` of ``timings_s``, and ``rules``, ``output``)
<= 0.25 s. Prints JSON lines:

- ``rules_check``, per installation: child CPU (user + system) and wall of ``--version`` and of
  ``rules check`` for each ``--rules`` file (medians and minima of ``--repeat`` runs), and their
  ratios (median over median);
- ``fixed_cost``, per frame and installation: the child's CPU from its start to the start of
  ``prepare`` (``cpu_to_prepare_s``: a progress hook in the child records ``time.process_time``
  at each stage; the interpreter's own start-up before the hook, ~25 ms, is in the process CPU
  but not here), the whole process's CPU and wall, and ``timings_s``'s fixed part (wall).

Wall times swing with the machine's load; the CPU figures are the comparable ones. One untimed
run of each command first writes the bytecode (`frame_speed.CHILD_ENV`).
Run: ``.venv/bin/python bench/cold_start.py [--afford A,B] [--frames a,b] [--repeat 5]``.
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import sys
import tempfile
from pathlib import Path

from frame_speed import FRAMES, ROOT, SCENES, timed

#: run in the child: ``afford.cli.main`` with a hook recording the CPU at each progress event
HOOK = """
import json, sys, time
import afford.progress as P
marks = {}
call = P.Progress.__call__
def hook(self, stage, done):
    marks.setdefault(f"{stage}:{done:g}", time.process_time())
    return call(self, stage, done)
P.Progress.__call__ = hook
from afford.cli import main
status = main(sys.argv[1:])
print(json.dumps(marks), file=sys.stderr)
sys.exit(status)
"""

FIXED = ("startup", "setup", "load", "prepare", "rules", "output")
"""The stages of ``timings_s`` that are not the grid path's own."""


def _stats(values: list[float]) -> dict[str, float]:
    return {"median": round(statistics.median(values), 4), "min": round(min(values), 4)}


def rules_check(affords: list[str], rules: list[Path], repeat: int) -> None:
    cmds = {"version": ["--version"]}
    cmds |= {f"check {r.name}": ["rules", "check", str(r)] for r in rules}
    runs: dict[tuple[str, str], dict[str, list[float]]] = {}
    for i in range(repeat + 1):
        for afford in affords:
            for name, args in cmds.items():
                wall, cpu, proc = timed([afford, *args])
                if proc.returncode != 0:
                    raise SystemExit(f"{afford} {' '.join(args)}: {proc.stderr[-300:]}")
                if i:  # the first round writes the bytecode
                    row = runs.setdefault((afford, name), {"cpu": [], "wall": []})
                    row["cpu"].append(cpu)
                    row["wall"].append(wall)
    for afford in affords:
        out: dict = {"bench": "rules_check", "afford": afford, "runs": repeat}
        version = runs[(afford, "version")]
        for name in cmds:
            d = runs[(afford, name)]
            out[name] = {"cpu_s": _stats(d["cpu"]), "wall_s": _stats(d["wall"])}
            if name != "version":
                ratio = statistics.median(d["cpu"]) / statistics.median(version["cpu"])
                wall_ratio = statistics.median(d["wall"]) / statistics.median(version["wall"])
                out[name]["over_version"] = {"cpu": round(ratio, 2), "wall": round(wall_ratio, 2)}
        out["load_average"] = round(os.getloadavg()[0], 1)
        print(json.dumps(out), flush=True)


def fixed_cost(affords: list[str], frames: list[Path], rule_file: Path, repeat: int) -> None:
    with tempfile.TemporaryDirectory() as tmp:
        out_json = Path(tmp) / "out.json"
        runs: dict[tuple[str, str], dict[str, list[float]]] = {}
        for i in range(repeat + 1):
            for frame in frames:
                for afford in affords:
                    python = str(Path(afford).with_name("python"))
                    # -I: not the working directory on sys.path (this checkout's afford/ folder
                    # would shadow another installation's package)
                    cmd = [python, "-I", "-c", HOOK, "extract", str(frame), "--rules"]
                    cmd += [str(rule_file)]
                    cmd += ["--path", "grid", "--json", str(out_json), "-q"]
                    wall, cpu, proc = timed(cmd)
                    if proc.returncode != 0:
                        raise SystemExit(f"{afford} {frame.name}: {proc.stderr[-300:]}")
                    if not i:
                        continue
                    marks = json.loads(proc.stderr.strip().splitlines()[-1])
                    timings = json.loads(out_json.read_text())["timings_s"]
                    row = runs.setdefault((frame.name, afford), {})
                    for key, value in (
                        ("cpu_to_prepare_s", marks["prepare:0"]),
                        ("process_cpu_s", cpu),
                        ("process_wall_s", wall),
                        ("fixed_wall_s", sum(timings.get(k, 0.0) for k in FIXED)),
                    ):
                        row.setdefault(key, []).append(value)
        for (frame_name, afford), row in runs.items():
            line = {"bench": "fixed_cost", "frame": frame_name, "afford": afford, "runs": repeat}
            line |= {key: _stats(values) for key, values in row.items()}
            line["load_average"] = round(os.getloadavg()[0], 1)
            print(json.dumps(line), flush=True)


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--afford", default=str(ROOT / ".venv" / "bin" / "afford"))
    parser.add_argument("--frames", default="pcl_office1,mosd_test24,cape_tunnel")
    parser.add_argument("--rules", default="rules/whole_body.aff,rules/table1.aff")
    parser.add_argument("--repeat", type=int, default=5)
    parser.add_argument("--only", choices=("rules_check", "fixed_cost"), default=None)
    args = parser.parse_args()
    affords = args.afford.split(",")
    rules = [(ROOT / r).resolve() for r in args.rules.split(",")]
    if args.only in (None, "rules_check"):
        rules_check(affords, rules, args.repeat)
    frames = [SCENES / f for f in args.frames.split(",") if f in FRAMES or (SCENES / f).is_dir()]
    frames = [f for f in frames if f.is_dir()]
    if args.only in (None, "fixed_cost") and frames:
        fixed_cost(affords, frames, rules[0], args.repeat)
    return 0


if __name__ == "__main__":
    sys.exit(main())
