"""Table I as printed (``rules/table1.aff``) against our rules (``rules/whole_body.aff``).

Prints, side by side for both files, precision and recall per affordance:

- on the generated scenes' *ground-truth* primitives (attachment given from the part names, as
  in ``tests/engine/test_table1_scenes.py``), and
- on the primitives *extracted* from those scenes (3 views, seeds ``--seeds``; attachment as
  the extraction decided it, as in ``tests/engine/test_table1_extracted.py``; skip with
  ``--no-extract``, a few minutes on the 2-core machine),
- on the recorded scenes with expectation files (``examples/expectations/*.yaml`` whose scene
  is recorded), scored as ``afford test`` scores them: a ``must`` that holds is a true positive,
  one that fails a false negative, a ``must_not`` that fires a false positive (`recorded_counts`;
  extraction is cached by ``afford test``'s cache, so a second run costs only the rules).

The expectations (which part of a generated scene should get which affordance for a
human-sized robot) are the tests' own, imported from ``tests/engine``, so the bench and the
tests cannot drift apart. One JSON line per (primitives, rule file, affordance), then a table.
Run: ``.venv/bin/python bench/rulesets.py [--no-extract] [--seeds 0,1]``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
RULE_FILES = {name: REPO / "rules" / f"{name}.aff" for name in ("table1", "whole_body")}
sys.path.insert(0, str(REPO / "tests" / "engine"))  # the expectations live with the tests

from afford.engine import load_rules  # noqa: E402
from afford.geometry import synthetic  # noqa: E402
from test_table1_scenes import AFFORDANCES, pr_table, score  # noqa: E402

Counts = dict[str, list[int]]  # affordance -> [tp, fp, fn]


def truth_counts(ruleset) -> Counts:
    """Ground-truth primitives of every generated scene (one view, 64 x 48, as the test)."""
    scenes = [synthetic.make_scene(n, n_views=1, width=64, height=48) for n in synthetic.SCENES]
    return score(ruleset, scenes, attachment=True)[0]


def extracted_counts(rulesets: dict, seeds: tuple[int, ...]) -> dict[str, Counts]:
    """Extracted primitives of every generated scene, each extraction scored with every file."""
    from afford.geometry.decompose import extract_primitives
    from test_table1_extracted import score_extracted

    cache: dict = {}

    def extracted(name: str, seed: int):
        if (name, seed) not in cache:
            synth = synthetic.make_scene(name, n_views=3, seed=seed)
            cache[name, seed] = (synth, extract_primitives(synth.scene, seed=seed))
        return cache[name, seed]

    return {
        key: score_extracted(rs, synthetic.SCENES, seeds, extracted) for key, rs in rulesets.items()
    }


def recorded_counts(rule_file: Path) -> Counts | None:
    """Per-affordance [tp, fp, fn] of ``rule_file`` over the recorded scenes' expectation files
    (``afford test``'s tallies: ``must`` held / failed, ``must_not`` fired), or None when the
    recorded scenes are absent."""
    from afford.expectations import metrics, run_tests

    files = sorted(p for p in (REPO / "examples" / "expectations").glob("*.yaml")
                   if not p.name.startswith("generated_"))  # fmt: skip
    run = run_tests(rule_file, files)
    if len(run.skipped) == len(run.files):
        return None
    tallies = metrics(run)
    return {
        a: [tallies.get(a, {}).get("tp", 0), tallies.get(a, {}).get("fp", 0),
            tallies.get(a, {}).get("fn", 0)]
        for a in AFFORDANCES
    }  # fmt: skip


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--no-extract", action="store_true", help="ground-truth primitives only")
    ap.add_argument("--seeds", default="0,1", help="seeds of the extracted scenes (default 0,1)")
    args = ap.parse_args()
    seeds = tuple(int(s) for s in args.seeds.split(","))
    rulesets = {key: load_rules(path) for key, path in RULE_FILES.items()}

    blocks: dict[str, dict[str, Counts]] = {
        "ground truth": {key: truth_counts(rs) for key, rs in rulesets.items()}
    }
    if not args.no_extract:
        blocks[f"extracted (seeds {args.seeds})"] = extracted_counts(rulesets, seeds)
    recorded = {key: recorded_counts(path) for key, path in RULE_FILES.items()}
    if all(c is not None for c in recorded.values()):
        blocks["recorded scenes"] = recorded  # type: ignore[assignment]

    for block, per_file in blocks.items():
        for key, counts in per_file.items():
            rows, _ = pr_table(counts)
            for a in AFFORDANCES:
                tp, fp, fn = counts[a]
                p, r = rows[a]
                print(
                    json.dumps(
                        {
                            "bench": "rulesets",
                            "primitives": block,
                            "rules": RULE_FILES[key].name,
                            "affordance": a,
                            "tp": tp,
                            "fp": fp,
                            "fn": fn,
                            "precision": round(p, 3),
                            "recall": round(r, 3),
                        }
                    )
                )
    head = f"{'':12s}" + "".join(f"{RULE_FILES[k].name + ' P / R':>22s}" for k in RULE_FILES)
    for block, per_file in blocks.items():
        print(f"\n{block}\n{head}")
        rows = {key: pr_table(counts)[0] for key, counts in per_file.items()}
        for a in AFFORDANCES:
            cells = "".join(f"{rows[k][a][0]:>14.2f} / {rows[k][a][1]:.2f}" for k in RULE_FILES)
            print(f"{a:12s}{cells}")
    if "recorded scenes" not in blocks:
        print("\nrecorded scenes: not scored (../shared/scenes is absent)")


if __name__ == "__main__":
    main()
