"""The ``afford`` command line (argparse).

``afford extract SCENE`` runs Algorithm 1 on a recorded scene and writes the ``afford.extract/1``
JSON, per-point labels and a figure; ``afford demo`` does the same on a built-in synthetic scene and
scores the result against its ground truth. Other command groups (``afford rules``,
``afford register``) plug in through their modules' ``register(subparsers)``.

Exit status: 0 on success, 2 for bad input or usage (one line ``afford: error: ...`` on stderr, no
traceback; set ``AFFORD_DEBUG=1`` for the traceback), 130 when interrupted.
"""

from __future__ import annotations

import argparse
import contextlib
import json
import os
import sys
from collections import Counter
from collections.abc import Iterator, Sequence
from pathlib import Path
from typing import Any

from afford import __version__

# argument types and output checks live in afford._args (shared with `afford register`)
from afford._args import CliError
from afford._args import check_output as _check_output
from afford._args import count as _count
from afford._args import positive_float as _positive_float
from afford._args import positive_int as _positive_int
from afford._args import up as _up
from afford.progress import Progress

PROG = "afford"

__all__ = ["build_parser", "format_summary", "main"]


class _HelpFormatter(argparse.ArgumentDefaultsHelpFormatter):
    """Show defaults, except ``None`` and ``False`` ones (they say nothing)."""

    def _get_help_string(self, action: argparse.Action) -> str:
        if action.default is None or action.default is False or action.default is argparse.SUPPRESS:
            return action.help or ""
        return super()._get_help_string(action) or ""


# -- parser -----------------------------------------------------------------------------------
def _add_quiet(parser: argparse.ArgumentParser) -> None:
    parser.add_argument("-q", "--quiet", action="store_true", help="no progress display on stderr")


def _add_extract(subparsers: Any) -> None:
    p = subparsers.add_parser(
        "extract",
        help="find planes, cylinders and spheres in a scene (Algorithm 1)",
        description=(
            "Load SCENE, extract typed primitives (planes, cylinders, spheres) with Algorithm 1 "
            "and write the afford.extract/1 JSON, per-point labels and a figure. SCENE is a cloud "
            "file (.ply, .pcd, .xyz/.txt, .npy with N x 3 or N x 6) or a folder with a scene.yaml "
            "manifest (also for RGB-D frames). Without --json a summary table is printed."
        ),
        formatter_class=_HelpFormatter,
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
        type=_up,
        default=None,
        metavar="X,Y,Z|auto",
        help="up direction (opposite to gravity); default: manifest or camera poses; "
        "'auto' estimates it from the dominant horizontal support plane",
    )
    p.add_argument(
        "--scale",
        type=_positive_float,
        default=None,
        metavar="S",
        help="file units to metres, e.g. 0.001 for a cloud in millimetres",
    )
    p.add_argument(
        "--rules", metavar="FILE", default=None, help="affordance rules (.aff) to evaluate"
    )
    p.add_argument(
        "--voxel",
        type=_positive_float,
        default=None,
        metavar="M",
        help="voxel size of the working cloud, m (default: ExtractParams.voxel_m)",
    )
    p.add_argument(
        "--tau-min",
        type=_count,
        default=None,
        metavar="N",
        help="Algorithm 1's tau_min: smallest segment (points) still fitted",
    )
    p.add_argument(
        "--tau-max",
        type=_count,
        default=None,
        metavar="N",
        help="Algorithm 1's tau_max: largest segment (points) fitted as a whole",
    )
    p.add_argument(
        "--no-attachment",
        action="store_true",
        help="skip the contact analysis that decides each primitive's free_standing (faster; "
        "every primitive then counts as free-standing)",
    )
    _add_quiet(p)
    p.set_defaults(func=cmd_extract)


def _add_demo(subparsers: Any) -> None:
    from afford.demo import DEFAULT_OUT, DEFAULT_SCENE

    p = subparsers.add_parser(
        "demo",
        help="run extraction on a built-in synthetic scene and score it against ground truth",
        description=(
            "Generate a built-in synthetic scene (the paper's scenes: obstacle arrangement, "
            "tunnel, staircase, kitchen sideboard) seen by simulated RGB-D cameras, run afford "
            "extract on it and "
            "write scene/, extract.json, labels.npy and primitives.png to the output folder; print "
            "the primitive-recovery F1 against the ground truth."
        ),
        formatter_class=_HelpFormatter,
    )
    p.add_argument("--out", metavar="DIR", type=Path, default=DEFAULT_OUT, help="output folder")
    p.add_argument(
        "--scene",
        metavar="NAME",
        default=DEFAULT_SCENE,
        help="built-in scene (afford.geometry.synthetic.SCENES)",
    )
    p.add_argument(
        "--views", metavar="N", type=_positive_int, default=3, help="simulated camera poses"
    )
    p.add_argument("--seed", metavar="N", type=int, default=0, help="scene and RANSAC seed")
    _add_quiet(p)
    p.set_defaults(func=cmd_demo)


def build_parser() -> argparse.ArgumentParser:
    """The ``afford`` argument parser with every sub-command registered."""
    parser = argparse.ArgumentParser(
        prog=PROG,
        description="Whole-body loco-manipulation affordances from depth data "
        "(Kaiser et al., Humanoids 2015).",
        epilog="Run 'afford COMMAND --help' for a command's options.",
    )
    parser.add_argument("--version", action="version", version=f"{PROG} {__version__}")
    subparsers = parser.add_subparsers(title="commands", dest="command", metavar="COMMAND")
    _add_extract(subparsers)
    _add_demo(subparsers)
    from afford import cli_register, cli_rules

    cli_rules.register(subparsers)  # rules check|fmt|explain, ontology export
    cli_register.register(subparsers)  # register FRAMES_DIR | A B
    return parser


# -- helpers ----------------------------------------------------------------------------------
def _save_npy(path: Path, array: Any) -> None:
    import numpy as np

    with open(path, "wb") as fh:  # exact file name (np.save on a name would append .npy)
        np.save(fh, np.ascontiguousarray(array, dtype=np.int32))


@contextlib.contextmanager
def _stdout_to_stderr() -> Iterator[None]:
    """Send everything written to stdout (Python or C level, e.g. open3d logs) to stderr."""
    sys.stdout.flush()
    saved = None
    try:
        saved = os.dup(1)
        os.dup2(2, 1)
    except OSError:
        saved = None
    try:
        with contextlib.redirect_stdout(sys.stderr):
            yield
    finally:
        sys.stderr.flush()
        if saved is not None:
            os.dup2(saved, 1)
            os.close(saved)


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


# -- commands ---------------------------------------------------------------------------------
def cmd_extract(args: argparse.Namespace) -> int:
    """``afford extract``."""
    from afford.extract import run_extract

    json_out = _check_output("--json", args.json)
    labels_out = _check_output("--labels", args.labels)
    segments_out = _check_output("--segments", args.segments)
    figure_out = _check_output("--figure", args.figure)
    segments_figure_out = _check_output("--segments-figure", args.segments_figure)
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
        )
        if value is not None
    }
    to_stdout = args.json == "-"
    guard = _stdout_to_stderr() if to_stdout else contextlib.nullcontext()
    progress = Progress(enabled=not args.quiet)
    try:
        with guard:
            result = run_extract(
                args.scene,
                up=args.up,
                scale=args.scale,
                seed=args.seed,
                rules=args.rules,
                params=overrides or None,
                segmentation=args.segmentation,
                progress=progress,
            )
            if labels_out is not None:
                _save_npy(labels_out, result.labels)
            if segments_out is not None:
                segments = getattr(result.extraction, "segments", None)
                if segments is None:
                    print(
                        f"{PROG}: warning: no segmentation ran; {args.segments} not written",
                        file=sys.stderr,
                    )
                else:
                    _save_npy(segments_out, segments)
            if segments_figure_out is not None:
                from afford.figures import save_segment_figure

                save_segment_figure(result.scene, result.extraction.segments, segments_figure_out)
            if figure_out is not None:
                from afford.figures import save_primitive_figure

                progress("figure", 0.0)
                save_primitive_figure(result.scene, result.labels, result.primitives, figure_out)
                progress("figure", 1.0)
            doc = result.to_json()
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
    else:
        print(format_summary(result))
    return 0


def cmd_demo(args: argparse.Namespace) -> int:
    """``afford demo``."""
    from afford.demo import run_demo

    progress = Progress(enabled=not args.quiet)
    try:
        demo = run_demo(
            args.out, scene=args.scene, views=args.views, seed=args.seed, progress=progress
        )
    except BaseException:
        progress.close()
        raise
    progress.close(final="done")
    print(format_summary(demo.result, max_rows=12))
    rec = demo.recovery
    print(
        f"recovery vs ground truth: F1 {rec.f1:.3f} (precision {rec.precision:.3f}, recall "
        f"{rec.recall:.3f}; {len(rec.matches)} of {rec.n_ground_truth} ground-truth primitives "
        f"matched by type and IoU >= 0.5, {rec.n_predicted} predicted)"
    )
    for key in ("json", "labels", "figure", "segments_figure", "recovery", "scene"):
        if key in demo.files:
            print(f"  {key:<15s} {demo.files[key]}")
    return 0


# -- entry point ------------------------------------------------------------------------------
def _error_types() -> tuple[type[BaseException], ...]:
    types: list[type[BaseException]] = [ValueError, OSError]
    try:  # RuleError may not subclass ValueError; import only if the engine is loaded already
        engine = sys.modules.get("afford.engine")
        rule_error = getattr(engine, "RuleError", None) if engine is not None else None
        if isinstance(rule_error, type) and issubclass(rule_error, BaseException):
            types.append(rule_error)
    except Exception:
        pass
    return tuple(types)


def _one_line(exc: BaseException) -> str:
    if isinstance(exc, OSError) and exc.strerror:
        where = exc.filename if exc.filename is not None else ""
        text = f"{where}: {exc.strerror}" if where else exc.strerror
    else:
        text = str(exc) or type(exc).__name__
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[0] if lines else type(exc).__name__


def main(argv: Sequence[str] | None = None) -> int:
    """Run the ``afford`` command line; returns the exit status."""
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # --help, --version, usage errors
        return int(exc.code) if isinstance(exc.code, int) else (0 if exc.code is None else 2)
    func = getattr(args, "func", None)
    if func is None:  # a command group without its sub-command: show that group's help
        target = parser
        for action in parser._actions:
            if isinstance(action, argparse._SubParsersAction) and args.command in action.choices:
                target = action.choices[args.command]
        target.print_help(sys.stderr)
        return 2
    try:
        return int(func(args) or 0)
    except KeyboardInterrupt:
        print(f"\n{PROG}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # `afford extract x --json - | head`
        with contextlib.suppress(OSError):
            devnull = os.open(os.devnull, os.O_WRONLY)
            os.dup2(devnull, sys.stdout.fileno())
        return 1
    except _error_types() as exc:
        if os.environ.get("AFFORD_DEBUG"):
            raise
        print(f"{PROG}: error: {_one_line(exc)}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
