"""Hash what extraction produces, to check that a refactor leaves every output identical.

For each built-in generated scene (seed 0, 3 views) and each recorded scene in
``../shared/scenes`` that loads as one cloud, runs :func:`afford.extract.run_extract` with
``rules/table1.aff`` and prints one JSON line: the scene, its point count and the SHA-256 of
the per-point labels, of the primitives' JSON and of the hypotheses' JSON (timings excluded).
Run before and after a change and compare: ``.venv/bin/python bench/output_hashes.py > a.jsonl``.
``--path grid`` hashes the organised-frame path instead (scenes that are not one organised frame
are skipped), ``--clutter`` with its clutter stages (``ExtractParams.grid_clutter``).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import sys
from pathlib import Path

import numpy as np

SCENES_DIR = Path(__file__).resolve().parents[1].parent / "shared" / "scenes"


def _sha(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()[:16]


def _hashes(result) -> dict:
    doc = result.to_json()
    return {
        "n_points": int(result.labels.shape[0]),
        "labels": _sha(np.ascontiguousarray(result.labels, dtype=np.int32).tobytes()),
        "primitives": _sha(json.dumps(doc["primitives"], sort_keys=True).encode()),
        "hypotheses": _sha(json.dumps(doc["hypotheses"], sort_keys=True).encode()),
        "n_primitives": len(doc["primitives"]),
    }


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--only", default=None, help="comma-separated scene names")
    ap.add_argument("--no-recorded", action="store_true")
    ap.add_argument("--path", default="points", choices=("points", "grid", "auto"),
                    help="ExtractParams.path (default points; run_extract's is auto)")  # fmt: skip
    ap.add_argument("--clutter", action="store_true", help="the grid path's clutter stages")
    args = ap.parse_args()
    from afford.extract import run_extract
    from afford.geometry.synthetic import SCENES, make_scene

    rules = Path(__file__).resolve().parents[1] / "rules" / "table1.aff"
    params = {"path": args.path, "grid_clutter": args.clutter}
    only = set(args.only.split(",")) if args.only else None
    for name in SCENES:
        if only and name not in only:
            continue
        synth = make_scene(name, n_views=3, seed=0)
        try:
            res = run_extract(synth.scene, seed=0, rules=rules, params=params)
        except ValueError as exc:  # --path grid: not one organised frame
            print(json.dumps({"scene": f"generated:{name}", "skipped": str(exc)[:120]}))
            continue
        print(json.dumps({"scene": f"generated:{name}", **_hashes(res)}), flush=True)
    if args.no_recorded or not SCENES_DIR.is_dir():
        return
    for folder in sorted(p for p in SCENES_DIR.iterdir() if (p / "scene.yaml").is_file()):
        if only and folder.name not in only:
            continue
        try:
            res = run_extract(folder, seed=0, rules=rules, params=params)
        except Exception as exc:  # sequences and pairs do not load as one scene (nor, with
            # --path grid, clouds that are not one organised frame)
            print(json.dumps({"scene": folder.name, "skipped": str(exc)[:120]}), flush=True)
            continue
        print(json.dumps({"scene": folder.name, **_hashes(res)}), flush=True)


if __name__ == "__main__":
    sys.exit(main())
