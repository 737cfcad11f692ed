"""Reachability map of the Talos left arm: build time, size on disk, inverse query latency.

Builds the map of rules/robots/talos.aff's left hand with N samples (default 10^6; target
<= 60 s on the 2-core development machine), saves it, and times inverse queries of grasps drawn
from the map's own forward kinematics (target <= 50 ms per grasp). Prints JSON lines.

    .venv/bin/python bench/reach.py [--samples N] [--processes P] [--queries Q]
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np
from afford.engine import load_rules
from afford.geometry.robot import RobotSpec, build_map, load_robot, query_base_poses
from afford.geometry.robot._map import _Worker

RULES = Path(__file__).resolve().parents[1] / "rules" / "robots" / "talos.aff"


def main() -> None:
    ap = argparse.ArgumentParser()
    ap.add_argument("--samples", type=int, default=1_000_000)
    ap.add_argument("--processes", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--queries", type=int, default=50)
    args = ap.parse_args()
    spec = RobotSpec.from_rules(load_rules(RULES))
    t = time.perf_counter()
    robot = load_robot(spec, "left")
    t_load = time.perf_counter() - t

    def cpu() -> float:
        own = resource.getrusage(resource.RUSAGE_SELF)
        kids = resource.getrusage(resource.RUSAGE_CHILDREN)
        return own.ru_utime + own.ru_stime + kids.ru_utime + kids.ru_stime

    c0, t = cpu(), time.perf_counter()
    m = build_map(robot, n_samples=args.samples, seed=0, processes=args.processes)
    t_build, cpu_build = time.perf_counter() - t, cpu() - c0
    with tempfile.TemporaryDirectory() as tmp:
        path = Path(tmp) / "talos_left.npz"
        m.save(path)
        size = path.stat().st_size
    h = m.header
    print(
        json.dumps(
            {
                "bench": "reach_build",
                "robot": "talos",
                "hand": "left",
                "samples": args.samples,
                "processes": args.processes,
                "load_s": round(t_load, 3),
                "build_s": round(t_build, 3),
                "build_cpu_s": round(cpu_build, 3),
                "load_average": os.getloadavg()[0],
                "cells": len(m.keys),
                "collision_checks": h["n_collision_checks"],
                "colliding": h["n_colliding"],
                "npz_bytes": size,
                "target_build_s": 60,
            }
        )
    )
    rng = np.random.default_rng(1)
    lo, hi = robot.lower_limits, robot.upper_limits
    w = _Worker(robot)
    # coverage: how many fresh collision-free configurations land in a reached cell
    Q = rng.uniform(lo, hi, (4000, len(lo)))
    Q = Q[~w.collides(Q)]
    coverage = float(m.reachable(w.fk(Q)).mean())
    print(
        json.dumps(
            {
                "bench": "reach_coverage",
                "fresh_free_configs": len(Q),
                "in_reached_cells": round(coverage, 4),
            }
        )
    )
    T = w.fk(rng.uniform(lo, hi, (args.queries, len(lo))))
    yaw = rng.uniform(-np.pi, np.pi, args.queries)
    times, found = [], 0
    for Tk, a in zip(T, yaw, strict=True):
        Rz = np.eye(4)
        Rz[:2, :2] = [[np.cos(a), -np.sin(a)], [np.sin(a), np.cos(a)]]
        Rz[:2, 3] = rng.uniform(-2, 2, 2)
        t = time.perf_counter()
        res = query_base_poses(m, Rz @ Tk)
        times.append(time.perf_counter() - t)
        found += len(res) > 0
    print(
        json.dumps(
            {
                "bench": "reach_query",
                "queries": args.queries,
                "median_ms": round(1e3 * float(np.median(times)), 3),
                "max_ms": round(1e3 * float(np.max(times)), 3),
                "with_base_poses": found,
                "target_ms": 50,
            }
        )
    )


if __name__ == "__main__":
    main()
