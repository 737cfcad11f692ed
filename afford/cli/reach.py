"""``afford reach build|query``: reachability maps of a hand; where to stand for a grasp."""

from __future__ import annotations

import argparse
import json
import math
import sys
from typing import Any

from afford.cli._args import check_output, finite_float, numbers, positive_int
from afford.cli._common import HelpFormatter, add_quiet
from afford.progress import Progress

__all__ = ["REACH_SCHEMA", "parse_grasp", "register"]

REACH_SCHEMA = "afford.reach/1"


def parse_grasp(text: str) -> tuple[float, ...]:
    """``--grasp X,Y,Z[,QX,QY,QZ,QW]``: 3 or 7 finite numbers (quaternion x, y, z, w)."""
    vals = numbers(text, (3, 7), "X,Y,Z[,QX,QY,QZ,QW]")
    if len(vals) == 7 and math.hypot(*vals[3:]) < 1e-9:
        raise argparse.ArgumentTypeError(f"the quaternion in {text!r} is zero")
    return vals


def register(subparsers: Any) -> None:
    """Add ``afford reach build`` and ``afford reach query``."""
    p = subparsers.add_parser(
        "reach",
        help="reachability maps of a robot hand; floor poses from which a grasp is reachable",
        description="Build a hand's reachability map from the robot's URDF (the rule file's robot "
        "block), or query one: the best floor poses (x, y, yaw) for a grasp. See "
        "docs/reachability.md.",
        formatter_class=HelpFormatter,
    )
    sub = p.add_subparsers(title="commands", dest="reach_command", metavar="COMMAND")
    p.set_defaults(func=lambda args: (p.print_help(sys.stderr), 2)[1])

    b = sub.add_parser(
        "build",
        help="sample the hand's joint space into a reachability map (.npz)",
        description="Sample joint configurations of the chain from the robot block's root to "
        "the hand within the joint limits, drop self-colliding ones and count tool poses in a "
        "6-D grid (5 cm voxels x 128 orientation bins); write a compressed .npz.",
        formatter_class=HelpFormatter,
    )
    b.add_argument(
        "--robot", metavar="FILE.aff", required=True, help="rule file with a robot block"
    )
    b.add_argument("--hand", choices=("left", "right"), required=True, help="which hand")
    b.add_argument("-o", "--output", metavar="MAP.npz", required=True, help="map to write")
    b.add_argument(
        "--samples", type=positive_int, default=1_000_000, metavar="N", help="configurations"
    )
    b.add_argument("--seed", type=int, default=0, metavar="N", help="same seed, same map")
    add_quiet(b)
    b.set_defaults(func=run_build)

    q = sub.add_parser(
        "query",
        help="best floor poses of the robot for a grasp pose",
        description="Inverse reachability: the floor poses (x, y, yaw of the robot's footprint) "
        "from which the grasp is reachable, best first, in the grasp's own frame (z up, the "
        "floor at --floor). Without a quaternion any hand orientation counts.",
        formatter_class=HelpFormatter,
    )
    q.add_argument("map", metavar="MAP.npz", help="map from 'afford reach build'")
    q.add_argument(
        "--grasp",
        type=parse_grasp,
        required=True,
        metavar="X,Y,Z[,QX,QY,QZ,QW]",
        help="tool pose: position (m) and optional hand orientation (z = approach)",
    )
    q.add_argument("--floor", type=finite_float, default=0.0, metavar="Z", help="floor height, m")
    q.add_argument("--top", type=positive_int, default=10, metavar="K", help="poses to list")
    q.add_argument("--json", metavar="OUT", default=None, help="write afford.reach/1 ('-': stdout)")
    q.add_argument("--figure", metavar="OUT.png", default=None, help="write a Fig. 7-style PNG")
    q.set_defaults(func=run_query)


def run_build(args: argparse.Namespace) -> int:
    """``afford reach build``."""
    from afford.engine import load_rules
    from afford.geometry.robot import RobotSpec, build_map, load_robot

    out = check_output("-o", args.output)
    assert out is not None
    spec = RobotSpec.from_rules(load_rules(args.robot))
    with Progress(enabled=not args.quiet) as progress:
        progress("load robot", 0.0)
        robot = load_robot(spec, args.hand)
        m = build_map(robot, n_samples=args.samples, seed=args.seed, progress=progress)
    m.save(out)
    h = m.header
    print(
        f"{out}: {spec.name} {args.hand} hand ({robot.hand_frame}), {len(robot.chain)} joints, "
        f"{len(m.keys)} cells reached by {args.samples} samples "
        f"({h['n_colliding']} of {h['n_collision_checks']} checked self-collide)"
    )
    return 0


def run_query(args: argparse.Namespace) -> int:
    """``afford reach query``."""
    import numpy as np
    from afford.geometry.robot import ReachMap, query_base_poses
    from scipy.spatial.transform import Rotation

    json_out = check_output("--json", args.json)
    fig_out = check_output("--figure", args.figure)
    m = ReachMap.load(args.map)
    g = args.grasp
    T = np.eye(4)
    T[:3, 3] = g[:3]
    free = len(g) == 3
    if not free:
        T[:3, :3] = Rotation.from_quat(np.asarray(g[3:]) / np.linalg.norm(g[3:])).as_matrix()
    res = query_base_poses(m, T, floor_m=args.floor, free_orientation=free)
    doc = {
        "schema": REACH_SCHEMA,
        "map": str(args.map),
        "robot": m.header.get("robot"),
        "hand": m.header.get("hand"),
        "grasp": {
            "position": list(g[:3]),
            "orientation": None if free else [float(v) for v in g[3:]],
        },
        "floor": args.floor,
        "n_reaching": len(res),
        "base_poses": res.to_json(top=args.top),
    }
    if fig_out is not None:
        from afford.figures import save_base_pose_figure

        save_base_pose_figure(fig_out, res, T[:3, 3], floor_m=args.floor)
    if args.json is not None:
        text = json.dumps(doc, indent=2)
        if args.json == "-":
            print(text)
        else:
            assert json_out is not None
            json_out.write_text(text + "\n", encoding="utf-8")
            _table(doc, m)
    else:
        _table(doc, m)
    return 0


def _table(doc: dict[str, Any], m: Any) -> None:
    poses = doc["base_poses"]
    print(f"{doc['map']}: {doc['robot']} {doc['hand']} hand; {doc['n_reaching']} floor poses reach")
    if not poses:
        print("no floor pose reaches this grasp")
        return
    print(f"{'x m':>8} {'y m':>8} {'yaw deg':>8} {'score':>7}")
    for p in poses:
        print(f"{p['x']:>8.3f} {p['y']:>8.3f} {math.degrees(p['yaw']):>8.1f} {p['score']:>7.3f}")
