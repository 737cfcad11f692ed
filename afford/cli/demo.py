"""``afford demo``: the pipeline on a built-in synthetic scene, scored against its ground truth."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from afford.cli._args import positive_int
from afford.cli._common import HelpFormatter, add_quiet
from afford.cli.extract import format_summary
from afford.progress import Progress

__all__ = ["NEXT_STEPS", "register", "run"]

NEXT_STEPS = """
next, the rest of the paper's loop on built-in data:
  afford experiment --scenario box   # Fig. 8 in MuJoCo: perceive, validate by pushing, clear the
                                     # way (about 30 s; --scenario all runs the four scenarios)
  afford test rules/whole_body.aff examples/expectations/generated_obstacle.yaml
                                     # check a rule set against a scene's expectations
  afford serve                       # the HTTP service and its viewer page on 127.0.0.1:8000"""


def register(subparsers: Any) -> None:
    """Add ``afford demo``."""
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
        formatter_class=HelpFormatter,
    )
    p.add_argument("--out", metavar="DIR", type=Path, default=DEFAULT_OUT, help="output folder")
    p.add_argument(
        "--scene",
        metavar="NAME",
        default=DEFAULT_SCENE,
        help="built-in scene (afford.geometry.synthetic.SCENES)",
    )
    p.add_argument(
        "--views", metavar="N", type=positive_int, default=3, help="simulated camera poses"
    )
    p.add_argument("--seed", metavar="N", type=int, default=0, help="scene and RANSAC seed")
    p.add_argument(
        "--bare",
        action="store_true",
        help="hand the scene over as a SLAM system would: one fused PLY, x y z only, no sensor "
        "positions (thresholds then scale with the noise read from the data)",
    )
    add_quiet(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``afford demo``."""
    from afford.demo import run_demo

    progress = Progress(enabled=not args.quiet)
    try:
        demo = run_demo(
            args.out, scene=args.scene, views=args.views, seed=args.seed, progress=progress,
            bare=args.bare,
        )  # fmt: skip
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
    rules = demo.result.rules_path
    print(f"rules: {rules if rules else 'none (afford.engine or the built-in rules missing)'}")
    for key in ("json", "labels", "figure", "segments_figure", "recovery", "scene"):
        if key in demo.files:
            print(f"  {key:<15s} {demo.files[key]}")
    print(NEXT_STEPS)
    return 0
