"""``afford experiment``: the paper's experiment (Sec. III-A, Fig. 8) simulated in MuJoCo."""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from afford.cli._common import HelpFormatter, add_quiet, stdout_to_stderr
from afford.progress import Progress

__all__ = ["register", "run"]

SCENARIO_CHOICES = ("pipe", "chair", "box", "fixed-box", "all")


def register(subparsers: Any) -> None:
    """Add ``afford experiment``."""
    p = subparsers.add_parser(
        "experiment",
        help="perceive, validate by touch and clear the way in a MuJoCo simulation (Fig. 8)",
        description=(
            "Simulate the paper's experiment in MuJoCo: a robot (two floating hands with wrist "
            "force sensors and a head depth camera) perceives obstacles in its way with the "
            "full pipeline, picks the most disturbing one that carries a Push or Lift "
            "hypothesis, validates it by touch, and pushes or lifts it away until the corridor "
            "is clear. Writes report.md, report.json (afford.experiment/1), perception and "
            "force figures to the output folder."
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument("--scenario", choices=SCENARIO_CHOICES, default="all",
                   help="which of Fig. 8's scenarios to run")  # fmt: skip
    p.add_argument("--out", metavar="DIR", type=Path, default=Path("experiment-out"),
                   help="output folder")  # fmt: skip
    p.add_argument("--seed", metavar="N", type=int, default=0, help="sensor noise and RANSAC seed")
    p.add_argument("--fix", metavar="NAME,...", default=None,
                   help="weld these objects to the floor (pipe, chair, box)")  # fmt: skip
    p.add_argument("--mass", metavar="NAME=KG,...", default=None,
                   help="change object masses, e.g. box=60")  # fmt: skip
    p.add_argument("--json", metavar="OUT", default=None,
                   help="also write report.json here ('-': print it on stdout)")  # fmt: skip
    add_quiet(p)
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """``afford experiment``."""
    from afford.experiment.run import run_experiment

    progress = Progress(enabled=not args.quiet)
    to_stdout = args.json == "-"
    try:
        with stdout_to_stderr():
            result = run_experiment(
                args.scenario, out=args.out, seed=args.seed, fix=args.fix, masses=args.mass,
                json_path=None if to_stdout else args.json, progress=progress,
            )  # fmt: skip
    except BaseException:
        progress.close()
        raise
    progress.close(final="done")
    doc = result.report
    if to_stdout:
        import json

        print(json.dumps(doc, indent=2))
        return 0
    for s in doc["scenarios"]:
        steps = (
            "; ".join(
                f"{st['hypothesis']} on {st['touched'] or '?'}: {st['decision']}"
                + (f", {st['outcome']}" if st["outcome"] else "")
                for st in s["steps"]
            )
            or "no action"
        )
        clear = "clear" if s["corridor_clear"] else "blocked"
        print(f"{s['name']:<10s} {steps} -> corridor {clear} ({s['stop_reason']})")
    print(f"report: {result.out / 'report.md'}")
    return 0
