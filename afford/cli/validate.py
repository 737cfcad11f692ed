"""``afford validate EXTRACT.json --hypothesis ID --forces FILE``: one validation trial.

Reads a hypothesis from an ``afford.extract/1`` document, decides its force strategy (1a, 1b,
2a, 2b) from a measured force series or strategy 3 from a before and an after scan, and
updates its confidence (in ``--state`` when given). Prints the decision, the measured
resistance, the threshold and the new confidence; ``--json`` writes ``afford.validation/1``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path
from typing import Any

from afford.cli._args import CliError, check_output, positive_float
from afford.cli._common import HelpFormatter

__all__ = ["SCHEMA", "find_hypothesis", "read_extract", "register", "run"]

SCHEMA = "afford.validation/1"


def _vector(n: int, what: str):  # argparse type: "X,Y,Z" -> tuple
    def parse(text: str) -> tuple[float, ...]:
        from afford.validation import ValidationInputError, parse_vector

        try:
            return parse_vector(text, n, name=what)
        except ValidationInputError as exc:
            raise argparse.ArgumentTypeError(str(exc).removeprefix(f"{what}: ")) from None

    return parse


def register(subparsers: Any) -> None:
    """Add ``afford validate``."""
    p = subparsers.add_parser(
        "validate",
        help="decide a hypothesis from a force series (or two scans) and update its confidence",
        description=(
            "Validate one hypothesis of EXTRACT.json (afford.extract/1) by touch: a force series "
            "(CSV t,fx,fy,fz[,tx,ty,tz] or JSON columns; the force the hand applies, world frame, "
            "N) decides strategies 1a/1b/2a/2b against the rule's threshold; --before/--after "
            "scans decide strategy 3 from the primitive's displacement. Prints the decision, "
            "resistance, threshold and new confidence. See docs/validation.md."
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument(
        "extract", metavar="EXTRACT.json", help="afford extract --rules ... --json output"
    )
    p.add_argument("--hypothesis", metavar="ID", required=True, help="hypothesis id, e.g. push-4")
    p.add_argument("--forces", metavar="FILE", default=None, help="force series, .csv or .json")
    p.add_argument(
        "--state",
        metavar="STATE.json",
        default=None,
        help="confidences and evidence history (afford.validation-state/1), updated atomically; "
        "created when absent",
    )
    p.add_argument(
        "--json", metavar="OUT", default=None, help="write afford.validation/1; '-': JSON only"
    )
    p.add_argument(
        "--direction",
        metavar="X,Y,Z",
        type=_vector(3, "--direction"),
        default=None,
        help="push/pull direction (world; write --direction=-1,0,0 for a leading minus); "
        "default the hypothesis' (along ...), else |F|",
    )
    p.add_argument(
        "--frame",
        choices=("world", "sensor"),
        default="world",
        help="frame of the readings; 'sensor' needs --orientation",
    )
    p.add_argument(
        "--orientation",
        metavar="QX,QY,QZ,QW",
        type=_vector(4, "--orientation"),
        default=None,
        help="the sensor's orientation in the world (quaternion x, y, z, w)",
    )
    p.add_argument(
        "--sign",
        choices=("action", "reaction"),
        default="action",
        help="'reaction': the sensor reports the force on itself (readings negated)",
    )
    p.add_argument(
        "--force-limit",
        metavar="N",
        type=positive_float,
        default=None,
        help="the robot's force limit, N: a resistance at it counts as saturated",
    )
    p.add_argument(
        "--before", metavar="SCAN", default=None, help="scan before the push (strategy 3)"
    )
    p.add_argument("--after", metavar="SCAN", default=None, help="scan after the push (strategy 3)")
    p.add_argument(
        "--same-frame",
        action="store_true",
        help="the two scans share one frame: skip their registration",
    )
    p.set_defaults(func=run)


def read_extract(path: str) -> dict[str, Any]:
    """An ``afford.extract/1`` document; errors name the file and line."""
    from afford.validation import ValidationInputError, read_json

    doc = read_json(path)
    if not isinstance(doc, dict) or doc.get("schema") != "afford.extract/1":
        got = doc.get("schema") if isinstance(doc, dict) else type(doc).__name__
        raise ValidationInputError(
            f"{path}: field 'schema': expected 'afford.extract/1', got {got!r}"
        )
    if not isinstance(doc.get("hypotheses"), list) or not doc["hypotheses"]:
        raise ValidationInputError(f"{path}: no hypotheses (run afford extract with --rules)")
    return doc


def find_hypothesis(doc: dict[str, Any], hyp_id: str, path: str) -> dict[str, Any]:
    """The hypothesis ``hyp_id`` of an extract document."""
    from afford.validation import ValidationInputError

    for h in doc["hypotheses"]:
        if isinstance(h, dict) and h.get("id") == hyp_id:
            if not isinstance(h.get("validation"), dict):
                raise ValidationInputError(f"{path}: hypothesis {hyp_id}: no 'validation' block")
            return h
    ids = [h.get("id") for h in doc["hypotheses"] if isinstance(h, dict)]
    more = ", ..." if len(ids) > 8 else ""
    raise ValidationInputError(
        f"{path}: no hypothesis {hyp_id!r} (there are {', '.join(map(str, ids[:8]))}{more})"
    )


def belief_for(state: Any, hyp: dict[str, Any], plan: Any, state_path: str | None) -> Any:
    """The hypothesis' belief from the state, or a fresh one from its plan."""
    from afford.validation import Belief, ValidationInputError

    old = state.hypotheses.get(hyp["id"]) if state is not None else None
    if old is None:
        return Belief.from_plan(
            hyp["id"], plan, affordance=hyp.get("affordance"), primitive=hyp.get("primitive")
        )
    if (old.affordance, old.primitive) != (hyp.get("affordance"), hyp.get("primitive")):
        raise ValidationInputError(
            f"{state_path}: {hyp['id']} is {old.affordance} on primitive {old.primitive} there, "
            f"{hyp.get('affordance')} on primitive {hyp.get('primitive')} in this extract"
        )
    return old


def _displacement_evidence(args: argparse.Namespace, doc: dict, hyp: dict, plan: Any) -> Any:
    from afford.geometry.displacement import primitive_displacement, primitive_points
    from afford.geometry.io import load_scene
    from afford.validation import ValidationInputError, decide_displacement

    prims = {p.get("id"): p for p in doc.get("primitives", []) if isinstance(p, dict)}
    prim = prims.get(hyp.get("primitive"))
    if prim is None:
        raise ValidationInputError(f"{args.extract}: primitive {hyp.get('primitive')} is missing")
    before = load_scene(args.before).points
    after = load_scene(args.after).points
    rms = float(prim.get("params", {}).get("rms") or 0.0)
    inliers = primitive_points(before, prim, threshold_m=max(3.0 * rms, 0.01))
    if inliers.size < 20:
        raise ValidationInputError(
            f"{args.before}: only {inliers.size} points on primitive {prim['id']}: is this the "
            "scan the extract came from?"
        )
    direction = args.direction if args.direction is not None else plan.direction
    m = primitive_displacement(
        before, inliers, after, direction=direction, register=not args.same_frame
    )
    return decide_displacement(m, plan, hypothesis=hyp["id"], source=str(args.after))


def run(args: argparse.Namespace) -> int:
    """Run ``afford validate``; exit 0 whatever the decision (it is evidence either way)."""
    from afford.validation import (
        load_state,
        read_series,
        save_state,
        select_plan,
        update_confidence,
        validate,
    )

    json_out = check_output("--json", args.json)
    if (args.before is None) != (args.after is None):
        raise CliError("--before and --after go together (strategy 3)")
    scans = args.before is not None
    if not scans and args.forces is None:
        raise CliError("give --forces FILE (or --before A --after B for strategy 3)")
    if args.frame == "sensor" and args.orientation is None:
        raise CliError("--frame sensor needs --orientation QX,QY,QZ,QW")
    if args.frame == "world" and args.orientation is not None:
        raise CliError("--orientation is for --frame sensor")
    doc = read_extract(args.extract)
    hyp = find_hypothesis(doc, args.hypothesis, args.extract)
    src = f"{args.extract}: hypothesis {args.hypothesis}: validation"
    plan = select_plan(
        hyp["validation"], measure="displacement" if scans else "resistance", source=src
    )
    state = load_state(args.state) if args.state else None
    belief = belief_for(state, hyp, plan, args.state)
    force_ev = None
    if args.forces is not None:
        series = read_series(args.forces)
        force_plan = plan if not scans else None
        if scans:
            try:
                force_plan = select_plan(hyp["validation"], measure="resistance", source=src)
            except ValueError:
                force_plan = None
        if force_plan is not None:
            force_ev = validate(
                series,
                force_plan,
                direction=args.direction,
                frame=args.frame,
                q_world_sensor_xyzw=args.orientation,
                sign=args.sign,
                force_limit_n=args.force_limit,
                hypothesis=hyp["id"],
            )
    evidence = _displacement_evidence(args, doc, hyp, plan) if scans else force_ev
    if evidence is None:  # cannot happen: without scans --forces is required
        raise CliError("nothing to validate")
    for k, u in enumerate(belief.history):
        old = u.evidence
        if (old.source, old.strategy, old.value) == (
            evidence.source,
            evidence.strategy,
            evidence.value,
        ):
            raise CliError(
                f"{evidence.source}: already counted for {hyp['id']} (evidence {k + 1} of "
                f"{len(belief.history)} in {args.state}); each trial needs its own recording"
            )
    after = update_confidence(belief, evidence)
    if state is not None:
        save_state(state.with_belief(after), args.state)
    out = {
        "schema": SCHEMA,
        "hypothesis": hyp["id"],
        "affordance": hyp.get("affordance"),
        "primitive": hyp.get("primitive"),
        "strategy": evidence.strategy,
        "decision": evidence.decision,
        "reason": evidence.reason,
        "resistance_N": force_ev.value if force_ev is not None else None,
        "threshold_N": plan.threshold if not scans else None,
        "displacement_m": evidence.value if scans else None,
        "threshold_m": plan.threshold if scans else None,
        "confidence_before": belief.confidence,
        "confidence_after": after.confidence,
        "status_before": belief.status,
        "status_after": after.status,
        "validated_at": after.validated_at,
        "refuted_at": after.refuted_at,
        "state": args.state,
        "evidence": evidence.to_json(),
    }
    text = json.dumps(out, indent=2, allow_nan=False) + "\n"
    if args.json == "-":
        sys.stdout.write(text)
        return 0
    if json_out is not None:
        Path(json_out).write_text(text, encoding="utf-8")
    sys.stdout.write(format_result(out) + "\n")
    return 0


def format_result(out: dict[str, Any]) -> str:
    """The human-readable lines of one ``afford.validation/1`` result."""
    ev = out["evidence"]
    q = ev.get("quality") or {}
    lines = [
        f"{out['hypothesis']} ({out['affordance']} on primitive {out['primitive']}), strategy "
        f"{out['strategy']}: {out['decision']} — {out['reason']}"
    ]
    if out["strategy"] == "3":
        d = out["displacement_m"]
        meas = "not measured" if d is None else f"{d:.4g} m"
        lines.append(
            f"  displacement {meas} (threshold {ev['op']} {out['threshold_m']:g} m), "
            f"{q.get('n_points')} points, {100 * (q.get('fitness') or 0):.0f} % matched, "
            f"registration {q.get('registration')}"
        )
        if out["resistance_N"] is not None:
            lines.append(f"  push resistance {out['resistance_N']:.4g} N")
    else:
        r = out["resistance_N"]
        meas = "not measured" if r is None else f"{r:.4g} N"
        sat = f", saturated ({q.get('saturation')})" if q.get("saturated") else ""
        onset = q.get("onset_s")
        lines.append(
            f"  resistance {meas} (threshold {ev['op']} {out['threshold_N']:g} N), noise "
            f"{q.get('noise_n', 0):.2g} N, onset "
            f"{'-' if onset is None else f'{onset:.3f} s'}, {q.get('n_samples')} samples at "
            f"{q.get('rate_hz', 0):.0f} Hz{sat}"
        )
    where = f"  [state: {out['state']}]" if out["state"] else "  (no --state: not kept)"
    lines.append(
        f"  confidence {out['confidence_before']:.3f} → {out['confidence_after']:.3f} "
        f"({out['status_after']}; validated at {out['validated_at']:g}, refuted at "
        f"{out['refuted_at']:g}){where}"
    )
    return "\n".join(lines)
