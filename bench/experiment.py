"""Wall time of `afford experiment` per scenario and where it goes; one JSON line per scenario.

Each scenario of Fig. 8 runs once through :func:`afford.experiment.loop.run_scenario` with the
defaults of ``afford experiment`` (3 head-camera views at 400 x 300, Kinect noise, the full
pipeline with ``rules/robots/talos.aff``): ``seconds`` is the whole scenario, ``perception_s``
ray casting plus extraction and rules (``raycast_s`` of it the mj_multiRay casts and the noise
model), ``validation_s`` the touch trials (simulation and afford.validation), ``execution_s``
the OAC's push or lift, ``other_s`` building the world and loading the rules.

Run: ``.venv/bin/python bench/experiment.py [--scenario NAME ...] [--seed N]``. Figures are of
whatever machine runs it (a shared 2-core machine is noisy).
"""

from __future__ import annotations

import argparse
import json
import time

from afford.experiment.loop import ExperimentParams, run_scenario
from afford.experiment.world import SCENARIOS, make_scenario


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--scenario", nargs="*", default=list(SCENARIOS), choices=SCENARIOS)
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args()
    total = 0.0
    for name in args.scenario:
        t0 = time.perf_counter()
        run = run_scenario(make_scenario(name), ExperimentParams(seed=args.seed))
        seconds = time.perf_counter() - t0
        total += seconds
        t = run.timings_s
        spent = t["perception"] + t["validation"] + t["execution"]
        print(
            json.dumps(
                {
                    "bench": "experiment",
                    "scenario": name,
                    "seconds": round(seconds, 2),
                    "perception_s": round(t["perception"], 2),
                    "raycast_s": round(t["perception_raycast"], 2),
                    "validation_s": round(t["validation"], 2),
                    "execution_s": round(t["execution"], 2),
                    "other_s": round(seconds - spent, 2),
                    "n_perceptions": len(run.perceptions),
                    "n_points": [r.scene.n_valid for r in run.perceptions],
                    "extract_s": [round(r.timings_s["total"], 2) for r in run.perceptions],
                    "stop_reason": run.stop_reason,
                }
            )
        )
    print(json.dumps({"bench": "experiment", "scenario": "all", "seconds": round(total, 2)}))


if __name__ == "__main__":
    main()
