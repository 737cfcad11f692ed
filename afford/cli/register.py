"""``afford register``: register and fuse an RGB-D sequence, or globally register two clouds.

* ``afford register FRAMES_DIR -o cloud.ply [--trajectory OUT.txt] [--every N] [--voxel M]``
  estimates the camera poses of a folder of depth frames (odometry, keyframes, loop closures, pose
  graph), fuses the frames into one voxel-filtered cloud (``--tsdf``: a TSDF's extracted cloud),
  writes it as binary PLY and the trajectory in TUM format.
* ``afford register A B [-o T.txt]`` registers cloud A onto cloud B without an initial guess
  (FPFH + RANSAC + ICP) and writes the 4 x 4 ``T`` with ``p_B = T @ p_A``.

Progress goes to stderr, results to stdout; bad input is one line on stderr and exit status 2
(handled by ``afford.cli.main``).
"""

from __future__ import annotations

import argparse
import json
import re
import sys
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any

from afford.cli._args import check_output, positive_float, positive_int

PROG = "afford register"

__all__ = ["register", "run_register"]

if TYPE_CHECKING:  # numpy is imported by the commands that run, not by `afford --help`
    import numpy as np


def register(subparsers: Any) -> None:
    """Add the ``register`` sub-command to an ``argparse`` sub-parser collection."""
    p = subparsers.add_parser(
        "register",
        help="register RGB-D frames into one cloud, or two clouds onto each other",
        description=(
            "With one folder of RGB-D frames (depth images with 'depth' in the name, a camera "
            "model such as camera-intrinsics.txt): estimate camera poses by ICP odometry with "
            "keyframes, loop closures and pose-graph optimisation, then fuse the frames into one "
            "cloud. With two clouds A B (.ply, .pcd, .xyz, .npy): find T with p_B = T @ p_A by "
            "FPFH + RANSAC + ICP, no initial guess needed."
        ),
    )
    p.add_argument("inputs", nargs="+", metavar="INPUT", help="FRAMES_DIR, or two cloud files A B")
    p.add_argument(
        "-o", "--output", default=None,
        help="frames: the fused cloud (.ply, required); clouds: the 4x4 T as text "
        "(default: stdout)",
    )  # fmt: skip
    p.add_argument(
        "--trajectory", metavar="OUT.txt", default=None,
        help="write camera poses in TUM format: 'timestamp tx ty tz qx qy qz qw', camera-to-world, "
        "quaternion xyzw; timestamp = frame number from the file name; skipped frames left out",
    )  # fmt: skip
    p.add_argument(
        "--every",
        type=positive_int,
        default=1,
        metavar="N",
        help="use every N-th frame (default 1: all)",
    )
    p.add_argument("--max-frames", type=positive_int, default=None, metavar="N",
                   help="use at most N frames (after --every)")  # fmt: skip
    p.add_argument(
        "--voxel", type=positive_float, default=None, metavar="M",
        help="frames: fusion voxel in metres (default 0.01); clouds: feature voxel (default 0.05)",
    )  # fmt: skip
    p.add_argument(
        "--tsdf", action="store_true", help="fuse with a TSDF volume instead of a voxel filter"
    )
    p.add_argument("--seed", type=int, default=0, help="RANSAC seed for two clouds (default 0)")
    p.add_argument(
        "--deterministic",
        action="store_true",
        help="clouds: single-threaded RANSAC, reproducible for a seed (open3d's multi-threaded "
        "RANSAC varies slightly from run to run)",
    )
    p.add_argument("--json", metavar="OUT.json", default=None,
                   help="write a JSON report (per-frame status, timings, fitness)")  # fmt: skip
    p.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")
    p.set_defaults(func=run_register)


def _say(msg: str, stream=None, *, end: str = "\n") -> None:
    """Write one message (stdout by default) and flush; the CLI never uses print()."""
    stream = sys.stdout if stream is None else stream
    stream.write(msg + end)
    stream.flush()


def _err(msg: str) -> ValueError:
    from afford.geometry.register import RegisterInputError

    return RegisterInputError(msg)


def run_register(args: argparse.Namespace) -> int:
    """Run ``afford register`` from parsed arguments; returns the exit status."""
    inputs = [Path(x) for x in args.inputs]
    if len(inputs) == 1:
        if not inputs[0].is_dir():
            raise _err(f"{inputs[0]}: expected a folder of RGB-D frames, or two cloud files A B")
        return _run_frames(inputs[0], args)
    if len(inputs) == 2:
        return _run_pair(inputs[0], inputs[1], args)
    raise _err(f"expected FRAMES_DIR or two clouds A B, got {len(inputs)} inputs")


# -- RGB-D sequence -----------------------------------------------------------------------------
class _Progress:
    """``register: frame 12/77, 9.8 frames/s`` on stderr: redrawn on a terminal, else every 10 %."""

    def __init__(self, label: str, enabled: bool) -> None:
        self.label = label
        self.enabled = enabled
        self.tty = sys.stderr.isatty()
        self.t0 = time.perf_counter()
        self.last = -1

    def __call__(self, done: int, total: int | None) -> None:
        if not self.enabled:
            return
        dt = max(time.perf_counter() - self.t0, 1e-9)
        total = total or done
        msg = f"register: {self.label} {done}/{total}, {done / dt:.1f} frames/s"
        step = max(1, total // 10)
        if self.tty:
            _say("\r" + msg, sys.stderr, end="\n" if done == total else "")
        elif done == total or done // step != self.last // step:
            _say(msg, sys.stderr)
        self.last = done


def _frame_number(path: Path, fallback: int) -> int:
    nums = re.findall(r"\d+", path.name)
    return int(nums[-1]) if nums else fallback


def _run_frames(folder: Path, args: argparse.Namespace) -> int:
    import numpy as np
    from afford.geometry.io.rgbd import find_frames
    from afford.geometry.register import (
        absolute_trajectory_error,
        fuse_registered,
        register_frames,
        subsample_frames,
        write_ply,
        write_tum,
    )

    if args.output is None:
        raise _err("register FRAMES_DIR needs -o OUT.ply for the fused cloud")
    if not str(args.output).lower().endswith(".ply"):
        raise _err(f"-o {args.output}: the fused cloud is written as PLY; name it *.ply")
    check_output("-o", args.output)
    check_output("--trajectory", args.trajectory)
    check_output("--json", args.json)

    frames = subsample_frames(find_frames(folder), every=args.every, max_frames=args.max_frames)
    paths = list(frames.depth_paths)
    gt = frames.poses
    names = [str(p) for p in paths]
    res = register_frames(frames, progress=_Progress("frame", not args.quiet))
    for w in res.warnings:
        _say(f"{PROG}: warning: {w}", sys.stderr)
    n_tracked = int(res.tracked.sum())
    if n_tracked == 0:
        raise _err(f"{folder}: no frame could be tracked (all depth images empty or invalid?)")
    t_fuse = time.perf_counter()
    scene = fuse_registered(
        frames,
        res.poses,
        voxel_m=args.voxel or 0.01,
        tsdf=args.tsdf,
        progress=_Progress("fusing frame", not args.quiet),
    )
    t_fuse = time.perf_counter() - t_fuse
    n_pts = write_ply(args.output, scene.points, None)
    stamps = np.array([_frame_number(p, k) for k, p in enumerate(paths)], float)
    n_traj = write_tum(args.trajectory, stamps, res.poses) if args.trajectory else 0

    report: dict[str, Any] = {
        "frames": len(paths),
        "tracked": n_tracked,
        "skipped": res.n_skipped,
        "keyframes": len(res.keyframes),
        "loop_closures": len(res.loop_closures),
        "points": n_pts,
        "output": str(args.output),
        "trajectory": args.trajectory,
        "wall_s": {**{k: round(v, 3) for k, v in res.wall_s.items()}, "fusion": round(t_fuse, 3)},
    }
    if gt is not None:
        ate = absolute_trajectory_error(res.poses, gt)
        report["ate_rmse_m_vs_given_poses"] = round(ate.rmse_m, 4)
    _say(
        f"registered {n_tracked}/{len(paths)} frames ({res.n_skipped} skipped, "
        f"{len(res.keyframes)} keyframes, {len(res.loop_closures)} loop closures); "
        f"{n_pts} points -> {args.output}"
        + (f"; trajectory ({n_traj} poses) -> {args.trajectory}" if args.trajectory else "")
        + (
            f"; ATE vs the folder's poses {report['ate_rmse_m_vs_given_poses'] * 100:.1f} cm"
            if gt is not None
            else ""
        )
    )
    if args.json:
        report["status"] = [
            {
                "file": names[s.index],
                "tracked": s.tracked,
                "keyframe": s.keyframe,
                "method": s.method,
                "fitness": None if not np.isfinite(s.fitness) else round(s.fitness, 4),
                "rmse_m": None if not np.isfinite(s.rmse_m) else round(s.rmse_m, 5),
                "reason": s.reason,
            }
            for s in res.status
        ]
        Path(args.json).write_text(json.dumps(report, indent=2) + "\n")
    return 0


# -- two clouds ---------------------------------------------------------------------------------
def _load_points(path: Path) -> np.ndarray:
    import numpy as np

    if not path.is_file():
        raise _err(f"{path}: no such file")
    if path.suffix.lower() == ".npy":
        try:
            arr = np.load(path, allow_pickle=False)
        except (OSError, ValueError) as exc:
            raise _err(f"{path}: cannot read the .npy file: {exc}") from None
        if arr.ndim != 2 or arr.shape[1] < 3 or arr.dtype.kind not in "fiu":
            raise _err(
                f"{path}: expected an (N, 3) (or N x 6) numeric array, got {arr.shape} {arr.dtype}"
            )
        pts = np.asarray(arr[:, :3], dtype=np.float64)
    else:
        try:
            from afford.geometry.io import load_scene
        except ImportError:
            from afford.geometry.io._load import load_scene
        pts = load_scene(path).points
    pts = pts[np.isfinite(pts).all(axis=1)]
    if pts.shape[0] < 10:
        raise _err(f"{path}: only {pts.shape[0]} finite points")
    return pts


def _run_pair(a: Path, b: Path, args: argparse.Namespace) -> int:
    import numpy as np
    from afford.geometry.register import global_register

    check_output("-o", args.output)
    check_output("--json", args.json)
    src = _load_points(a)
    ref = _load_points(b)
    if not args.quiet:
        _say(
            f"register: {a.name} ({len(src)} points) onto {b.name} ({len(ref)} points)", sys.stderr
        )
    t0 = time.perf_counter()
    r = global_register(
        src, ref, voxel_m=args.voxel or 0.05, seed=args.seed, deterministic=args.deterministic
    )
    dt = time.perf_counter() - t0
    header = (
        f"p_B = T @ p_A, A = {a}, B = {b}; fitness {r.fitness:.4f}, "
        f"inlier RMSE {r.inlier_rmse_m:.5f} m"
    )
    if args.output and args.output != "-":
        np.savetxt(args.output, r.T, fmt="%.9f", header=header)
        _say(f"{header}; T -> {args.output} ({dt:.2f} s)")
    else:
        np.savetxt(sys.stdout, r.T, fmt="%.9f", header=header)
    if args.json:
        Path(args.json).write_text(
            json.dumps(
                {
                    "T": r.T.tolist(),
                    "fitness": r.fitness,
                    "inlier_rmse_m": r.inlier_rmse_m,
                    "ransac_fitness": r.ransac_fitness,
                    "voxel_m": r.voxel_m,
                    "wall_s": round(dt, 3),
                },
                indent=2,
            )
            + "\n"
        )
    return 0
