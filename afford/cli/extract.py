"""``afford extract SCENE``: primitives (and, with ``--rules``, hypotheses) of one scene."""

from __future__ import annotations

import argparse
import atexit
import contextlib
import gc
import json
import sys
import time
from collections import Counter
from collections.abc import Sequence
from typing import Any

from afford.cli._args import CliError, base_pose, check_output, count, positive_float, up
from afford.cli._common import (
    PROG,
    HelpFormatter,
    add_quiet,
    process_age_s,
    save_npy,
    stdout_to_stderr,
)
from afford.progress import Progress
from afford.resources import DEFAULT_RULES, default_rules_path

__all__ = ["format_summary", "register", "run"]


def register(subparsers: Any) -> None:
    """Add ``afford extract``."""
    p = subparsers.add_parser(
        "extract",
        help="find planes, cylinders and spheres in a scene (Algorithm 1)",
        description=(
            "Load SCENE, extract typed primitives (planes, cylinders, spheres) with Algorithm 1 "
            "and write the afford.extract/1 JSON, per-point labels and a figure. SCENE is a cloud "
            "file (.ply, .pcd, .xyz/.txt, .npy with N x 3 or N x 6, raw float32 .bin with "
            "--columns) or a folder with a scene.yaml "
            "manifest (also for RGB-D frames). Without --json a summary table is printed."
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument("scene", metavar="SCENE", help="cloud file or folder with scene.yaml")
    p.add_argument(
        "--json",
        metavar="OUT",
        default=None,
        help="write the afford.extract/1 JSON to OUT; '-' prints only the JSON on stdout",
    )
    p.add_argument(
        "--labels",
        metavar="OUT.npy",
        default=None,
        help="write int32 primitive id per input point (file order, invalid points -1)",
    )
    p.add_argument(
        "--segments",
        metavar="OUT.npy",
        default=None,
        help="write int32 segment id per input point (-1 for none), when segmentation ran",
    )
    p.add_argument("--figure", metavar="OUT.png", default=None, help="write a Fig. 3c-style PNG")
    p.add_argument(
        "--segments-figure",
        metavar="OUT.png",
        default=None,
        help="write a Fig. 3b-style PNG of the segmentation",
    )
    p.add_argument(
        "--segmentation",
        choices=("euclidean", "lccp"),
        default="euclidean",
        help="segments Algorithm 1 runs on: Euclidean connected components of the voxel cloud, "
        "or locally convex connected patches (LCCP, Stein et al. 2014)",
    )
    p.add_argument(
        "--sensor",
        choices=("kinect", "realsense", "stereo", "laser"),
        default=None,
        help="depth noise model that scales the fit thresholds (default: kinect)",
    )
    p.add_argument(
        "--seed", type=int, default=0, metavar="N", help="RANSAC seed; same seed, same output"
    )
    p.add_argument(
        "--up",
        type=up,
        default=None,
        metavar="X,Y,Z|auto",
        help="up direction (opposite to gravity); default: manifest or camera poses; "
        "'auto' estimates it from the dominant horizontal support plane",
    )
    p.add_argument(
        "--scale",
        type=positive_float,
        default=None,
        metavar="S",
        help="file units to metres, e.g. 0.001 for a cloud in millimetres",
    )
    p.add_argument(
        "--columns",
        metavar="X,Y,Z,...",
        default=None,
        help="column layout of a raw little-endian float32 .bin cloud, e.g. x,y,z,intensity "
        "(KITTI) or x,y,z,r,g,b; a manifest's file entry may give its own (columns:)",
    )
    rules = p.add_mutually_exclusive_group()
    rules.add_argument(
        "--rules",
        metavar="FILE",
        default=None,
        help=f"affordance rules (.aff) to evaluate (default: the built-in {DEFAULT_RULES}, "
        "Table I with our changes; rules/table1.aff is the table as printed)",
    )
    rules.add_argument(
        "--no-rules", action="store_true", help="primitives only, no affordance hypotheses"
    )
    p.add_argument(
        "--robot",
        metavar="FILE.aff",
        default=None,
        help="rule file with a robot block (e.g. rules/robots/talos.aff): adds grasp_points to "
        "every primitive; its rules are evaluated when --rules is not given",
    )
    p.add_argument(
        "--map",
        metavar="MAP.npz",
        default=None,
        help="reachability map from 'afford reach build' for that robot: adds placements (best "
        "floor poses to stand) to every hypothesis",
    )
    p.add_argument(
        "--base",
        metavar="X,Y,YAW",
        type=base_pose,
        default=None,
        help="where the robot stands now (m, m, rad in the placements' floor frame; needs "
        "--map): every hypothesis gets reachable_grasp_points",
    )
    p.add_argument(
        "--voxel",
        type=positive_float,
        default=None,
        metavar="M",
        help="voxel size of the working cloud, m (default: ExtractParams.voxel_m)",
    )
    p.add_argument(
        "--tau-min",
        type=count,
        default=None,
        metavar="N",
        help="Algorithm 1's tau_min: smallest segment (points) still fitted",
    )
    p.add_argument(
        "--tau-max",
        type=count,
        default=None,
        metavar="N",
        help="Algorithm 1's tau_max: largest segment (points) fitted as a whole",
    )
    p.add_argument(
        "--path",
        choices=("auto", "grid", "points"),
        default=None,
        help="decomposition: 'auto' (default, as in the library, the HTTP service and afford "
        "test) the grid path for one organised frame (organised "
        "PCD, one RGB-D frame) and points otherwise; 'grid' the image grid of one organised "
        "frame (fast: neighbours, normals and regions from the grid, then Algorithm 1 on the "
        "pieces it leaves); 'points' the voxel/RANSAC path for any cloud; --segmentation lccp "
        "always takes points",
    )
    clutter = p.add_mutually_exclusive_group()
    clutter.add_argument(
        "--clutter",
        action="store_true",
        help="grid path: fit the pixels the grid leaves too (the paper's Algorithm 1 on each "
        "connected piece of them in the image: mugs, bottles, balls, rails); the default, "
        "accepted for older scripts",
    )
    clutter.add_argument(
        "--no-clutter",
        action="store_true",
        help="grid path: only the grid's own planes and cylinders and their rims (0.01-0.25 s CPU "
        "less a frame; small objects stay unlabelled)",
    )
    p.add_argument(
        "--no-attachment",
        action="store_true",
        help="skip the contact analysis that decides each primitive's free_standing (faster; "
        "every primitive then counts as free-standing)",
    )
    add_quiet(p)
    p.set_defaults(func=run)


def _fmt_vec(v: Sequence[float]) -> str:
    return "(" + ", ".join(f"{float(x):+.2f}" for x in v) + ")"


def _describe(p: Any) -> str:
    kind = p.type
    if kind == "plane":
        ext = getattr(p, "extent", (0.0, 0.0))
        return (
            f"normal {_fmt_vec(p.normal)}  area {p.area:.3f} m²  "
            f"extent {ext[0]:.2f} x {ext[1]:.2f} m"
        )
    if kind == "cylinder":
        return f"radius {p.radius:.3f} m  length {p.length:.2f} m  axis {_fmt_vec(p.axis)}"
    if kind == "sphere":
        return f"radius {p.radius:.3f} m  center {_fmt_vec(p.center)}"
    return ""


def format_summary(result: Any, *, max_rows: int = 30) -> str:
    """A short human-readable table of an :class:`~afford.extract.ExtractResult`."""
    doc_input = result.to_json()["input"]
    scene = result.scene
    prims = list(result.primitives)
    labels = result.labels
    valid = scene.valid
    assigned = int(((labels >= 0) & valid).sum())
    lines = [
        f"{doc_input.get('path')} ({doc_input.get('format')}): {scene.n_points} points, "
        f"{scene.n_valid} valid; up {_fmt_vec(scene.up)} ({scene.up_source})",
    ]
    if prims:
        lines.append(f"{'id':>4}  {'type':<8}  {'points':>8}  {'rms mm':>6}  parameters")
        for p in sorted(prims, key=lambda q: -q.n_points)[:max_rows]:
            lines.append(
                f"{p.id:>4}  {p.type:<8}  {p.n_points:>8}  {1000 * p.rms:>6.1f}  {_describe(p)}"
            )
        if len(prims) > max_rows:
            lines.append(f"   ... {len(prims) - max_rows} more (see --json)")
    counts = Counter(p.type for p in prims)
    kinds = (
        ", ".join(f"{n} {k}{'' if n == 1 else 's'}" for k, n in sorted(counts.items())) or "none"
    )
    share = 100.0 * assigned / max(scene.n_valid, 1)
    line = f"{len(prims)} primitives ({kinds}); {share:.1f} % of valid points assigned"
    if result.hypotheses:
        line += f"; {len(result.hypotheses)} affordance hypotheses"
    line += f"; {result.timings_s.get('total', 0.0):.2f} s"
    lines.append(line)
    return "\n".join(lines)


def _add_output_time(timings: dict[str, float], doc: dict[str, Any], seconds: float) -> None:
    """Record the seconds spent writing labels, segments and figures and building the JSON as
    ``timings_s["output"]`` (in the result and its document) and add them to ``total``, so that
    ``total`` is what the user waited up to the JSON text itself."""
    total = timings.pop("total", 0.0) + seconds
    timings.update(output=seconds, total=total)
    doc_timings = doc["timings_s"]
    doc_timings.pop("total", None)
    doc_timings.update(output=round(seconds, 6), total=round(total, 6))


def run(args: argparse.Namespace) -> int:
    """``afford extract``."""
    from afford.extract import run_extract

    json_out = check_output("--json", args.json)
    labels_out = check_output("--labels", args.labels)
    segments_out = check_output("--segments", args.segments)
    figure_out = check_output("--figure", args.figure)
    segments_figure_out = check_output("--segments-figure", args.segments_figure)
    if args.base is not None and args.map is None:
        raise CliError("--base: where the robot stands needs its reachability map (--map MAP.npz)")
    if args.map is not None and args.robot is None:
        raise CliError(f"--map {args.map}: needs --robot FILE.aff (the robot it was built for)")
    for flag, given in (("--clutter", args.clutter), ("--no-clutter", args.no_clutter)):
        if given and args.path == "points":
            raise CliError(
                f"{flag}: applies to the grid path (--path grid or auto); the points path fits "
                "every point anyway"
            )
    if args.tau_min is not None and args.tau_max is not None and args.tau_min >= args.tau_max:
        raise CliError(f"--tau-min {args.tau_min} must be smaller than --tau-max {args.tau_max}")
    overrides = {
        name: value
        for name, value in (
            ("voxel_m", args.voxel),
            ("tau_min", args.tau_min),
            ("tau_max", args.tau_max),
            ("sensor", args.sensor),
            ("attachment", False if args.no_attachment else None),
            ("path", args.path),  # None: ExtractParams' defaults, auto with clutter
            ("grid_clutter", False if args.no_clutter else None),
        )
        if value is not None
    }
    rules_path = args.rules
    note = None
    if rules_path is None and not args.no_rules:
        rules_path = default_rules_path()
        if rules_path is not None:
            note = (
                f"rules: the built-in {DEFAULT_RULES} ({rules_path}); --rules FILE for another "
                "file, --no-rules for none"
            )
    to_stdout = args.json == "-"
    guard = stdout_to_stderr() if to_stdout else contextlib.nullcontext()
    progress = Progress(enabled=not args.quiet)
    try:
        with guard:
            result = run_extract(
                args.scene,
                up=args.up,
                scale=args.scale,
                columns=args.columns,
                seed=args.seed,
                rules=rules_path,
                params=overrides or None,
                segmentation=args.segmentation,
                progress=progress,
                startup_s=process_age_s(),
                robot=args.robot,
                reach_map=args.map,
                robot_base=args.base,
            )
            t_output = time.perf_counter()
            if labels_out is not None:
                save_npy(labels_out, result.labels)
            segments = result.extraction.segments
            for out, path in (
                (segments_out, args.segments),
                (segments_figure_out, args.segments_figure),
            ):
                if out is not None and segments is None:
                    print(
                        f"{PROG}: warning: no segmentation ran; {path} not written", file=sys.stderr
                    )
            if segments_out is not None and segments is not None:
                save_npy(segments_out, segments)
            if segments_figure_out is not None and segments is not None:
                from afford.figures import save_segment_figure

                save_segment_figure(result.scene, segments, segments_figure_out)
            if figure_out is not None:
                from afford.figures import save_primitive_figure

                progress("figure", 0.0)
                grasps = None
                if result.grasp_points:
                    import numpy as np

                    grasps = np.vstack(
                        [g.positions for g in result.grasp_points.values()] + [np.zeros((0, 3))]
                    )
                save_primitive_figure(
                    result.scene, result.labels, result.primitives, figure_out, grasp_points=grasps
                )
                progress("figure", 1.0)
            doc = result.to_json()
            _add_output_time(result.timings_s, doc, time.perf_counter() - t_output)
            text = json.dumps(doc, indent=2, allow_nan=False) + "\n"
            if json_out is not None:
                json_out.write_text(text)
    except BaseException:
        progress.close()
        raise
    progress.close(final="done")
    if to_stdout:
        sys.stdout.write(text)
        sys.stdout.flush()
        if note is not None and not args.quiet:
            print(f"{PROG}: {note}", file=sys.stderr)
    else:
        print(format_summary(result))
        if note is not None:
            print(note)
    _freeze_at_exit()
    return 0


def _freeze_at_exit() -> None:
    """Keep the interpreter's exit from traversing every object left (numpy's, scipy's,
    pydantic's): 0.13-0.2 s of a grid extraction's wall time, after ``timings_s["total"]``.
    `gc.freeze` runs at exit (`atexit`), not now, so a program that calls the command in its
    own process (tests, a planner) keeps collecting its cycles as before."""
    global _FREEZE_REGISTERED
    if not _FREEZE_REGISTERED:
        atexit.register(gc.freeze)
        _FREEZE_REGISTERED = True


_FREEZE_REGISTERED = False
