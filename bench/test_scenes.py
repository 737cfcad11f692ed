"""``afford test`` over 20 scenes: a cold run, then a run after a rule edit (target <= 5 %).

The scenes: every recorded scene of ``../shared/scenes`` in ``RECORDED`` that is present, then
generated ones (``generated:NAME?seed=S&views=1``, 4 scenes x seeds) until there are 20. Each gets
an expectation file (support plane, a count, a ``contains`` selector that makes the report look
for near misses) in a temporary folder. Run 1 has an empty cache (perception runs for every
scene); then Support's least area ``lambda_1`` in a copy of ``rules/table1.aff`` is doubled and
run 2 checks the same files (every scene from the cache; only the rules are evaluated again).
Both runs are in this process with ``--jobs`` as given, so the second pays no interpreter
start-up.

Run: ``.venv/bin/python bench/test_scenes.py [--jobs 1] [--scenes 20] [--extract '{path:
points}']``. Prints JSON lines: one per run (``seconds``, ``extracted``, ``from_cache``, the
expectations' ``outcomes`` and which ``failed``) and ``ratio`` (run 2 / run 1). The files carry
no ``extract:`` unless ``--extract`` gives one: they run on the library's default path (since
session 9 ``auto``: the grid path with its clutter stages on the recorded organised frames and
the one-view generated scenes).
"""

from __future__ import annotations

import argparse
import json
import tempfile
import time
from collections import Counter
from pathlib import Path

from afford.expectations import run_tests

REPO = Path(__file__).resolve().parents[1]
SCENES = REPO.parent / "shared" / "scenes"
RECORDED = (
    "pcl_table_scene_mug",
    "pcl_milk_cartoon_clorox",
    "pcl_office1",
    "cape_tunnel",
    "mosd_learn0",
    "mosd_learn33",
    "mosd_test24",
    "mosd_test55",
)
GENERATED = ("obstacle", "tunnel", "staircase", "kitchen")

TEMPLATE = """schema: afford.expect/1
scene: {scene}
{extract}expect:
  - name: a horizontal plane supports
    select: {{shape: plane, normal: up, within: 10 deg, area: [0.1 m^2, null]}}
    must: [Support]
    must_not: [Manipulation]
  - name: graspable cylinders
    count: {{select: {{shape: cylinder, radius: [1 cm, 6 cm]}}, with: Grasp, at_least: 0}}
  - name: something near the origin
    select: {{contains: [0.0, 0.0, 0.5], tolerance: 10 cm}}
    must: [Support]
"""


def scene_list(n: int) -> list[str]:
    out = [str(SCENES / s) for s in RECORDED if (SCENES / s / "scene.yaml").is_file()]
    seed = 0
    while len(out) < n:
        out += [f"generated:{g}?seed={seed}&views=1" for g in GENERATED]
        seed += 1
    return out[:n]


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--jobs", type=int, default=1)
    ap.add_argument("--scenes", type=int, default=20)
    ap.add_argument("--extract", default="",
                    help="an extract: mapping for every file, e.g. '{path: points}' (default "
                         "none: ExtractParams' defaults, path auto)")  # fmt: skip
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        files = []
        for k, scene in enumerate(scene_list(args.scenes)):
            f = root / f"scene{k:02d}.yaml"
            extract = f"extract: {args.extract}\n" if args.extract else ""
            f.write_text(TEMPLATE.format(scene=scene, extract=extract))
            files.append(f)
        rules = root / "table1.aff"
        text = (REPO / "rules" / "table1.aff").read_text()
        rules.write_text(text)
        (root / "ontology.aff").write_text((REPO / "rules" / "ontology.aff").read_text())
        cache = root / "cache"
        times = []
        for run, label in enumerate(("cold", "after_rule_edit")):
            if run == 1:  # the rule edit: a λ doubled
                old = "const lambda_1 = 1.5 * robot.support_contact_area"  # Support's area
                assert old in text
                rules.write_text(text.replace(old, old.replace("1.5", "3.0")))
            t0 = time.perf_counter()
            result = run_tests(rules, files, jobs=args.jobs, cache_dir=cache)
            seconds = time.perf_counter() - t0
            times.append(seconds)
            line = {
                "bench": "test_scenes",
                "run": label,
                "scenes": len(files),
                "recorded": sum(not s.startswith("generated:") for s in scene_list(args.scenes)),
                "jobs": args.jobs,
                "seconds": round(seconds, 3),
                "extracted": sum(f.cache == "miss" for f in result.files),
                "from_cache": sum(f.cache == "hit" for f in result.files),
                "expectations": len(result.results),
                "extract": args.extract or None,
                "outcomes": dict(Counter(r.outcome for r in result.results)),
                "failed": sorted(
                    f"{Path(f.scene).name}: {r.name}"
                    for f in result.files
                    for r in f.results
                    if r.outcome in ("failed", "xpassed")
                ),
            }
            print(json.dumps(line), flush=True)
        ratio = times[1] / times[0]
        print(json.dumps({"bench": "test_scenes", "ratio": round(ratio, 4), "target": 0.05,
                          "ok": ratio <= 0.05}))  # fmt: skip


if __name__ == "__main__":
    main()
