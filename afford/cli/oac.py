"""``afford oac``: an Object-Action Complex from a validated hypothesis, and its outcomes.

* ``afford oac EXTRACT.json --hypothesis ID --state STATE.json [-o OAC.json]`` writes the
  ``afford.oac/1`` document; exit 1 with the reason when the hypothesis is not validated.
* ``afford oac outcome OAC.json --success|--failure [--state STATE.json]`` counts one
  execution in the OAC's reliability (the file is rewritten atomically; with ``--state`` the
  reliability is also recorded there under ``oacs``).
"""

from __future__ import annotations

import argparse
import json
import sys
from typing import Any

from afford.cli._args import CliError, check_output
from afford.cli._common import PROG, HelpFormatter

__all__ = ["register", "run"]

_USAGE = (
    f"{PROG} oac EXTRACT.json --hypothesis ID --state STATE.json [-o OAC.json]\n"
    f"       {PROG} oac outcome OAC.json (--success | --failure) [--state STATE.json]"
)


def register(subparsers: Any) -> None:
    """Add ``afford oac`` (and its ``outcome`` form)."""
    p = subparsers.add_parser(
        "oac",
        help="instantiate an Object-Action Complex from a validated hypothesis; record outcomes",
        usage=_USAGE,
        description=(
            "Instantiate the OAC (Krüger et al. 2011: execution spec E, predicted effect T, "
            "reliability M) of a hypothesis that validation has confirmed, as afford.oac/1 JSON; "
            "refused (exit 1) with the reason otherwise. 'oac outcome' updates an OAC's "
            "reliability after an execution. See docs/validation.md."
        ),
        formatter_class=HelpFormatter,
    )
    p.add_argument("target", nargs="+", metavar="EXTRACT.json | outcome OAC.json")
    p.add_argument("--hypothesis", metavar="ID", default=None, help="hypothesis id (instantiate)")
    p.add_argument("--state", metavar="STATE.json", default=None, help="afford validate's state")
    p.add_argument(
        "-o", "--output", metavar="OAC.json", default=None, help="write the OAC; '-': JSON only"
    )
    group = p.add_mutually_exclusive_group()
    group.add_argument(
        "--success", action="store_true", help="outcome: the predicted effect happened"
    )
    group.add_argument("--failure", action="store_true", help="outcome: it did not")
    p.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run ``afford oac``; 1 when the hypothesis is not validated."""
    if args.target[0] == "outcome":
        if len(args.target) != 2:
            raise CliError("usage: afford oac outcome OAC.json (--success | --failure)")
        if not (args.success or args.failure):
            raise CliError("oac outcome needs --success or --failure")
        if args.hypothesis is not None or args.output is not None:
            raise CliError("oac outcome takes OAC.json, --success|--failure and --state only")
        return _outcome(args.target[1], args.success, args.state)
    if len(args.target) != 1:
        raise CliError(f"usage: {_USAGE.splitlines()[0]}")
    if args.success or args.failure:
        raise CliError("--success/--failure belong to 'afford oac outcome OAC.json'")
    if args.hypothesis is None or args.state is None:
        raise CliError("afford oac EXTRACT.json needs --hypothesis ID and --state STATE.json")
    return _instantiate(args.target[0], args.hypothesis, args.state, args.output)


def _instantiate(extract: str, hyp_id: str, state_path: str, output: str | None) -> int:
    from afford.cli.validate import belief_for, find_hypothesis, read_extract
    from afford.engine.oac import OACRefused, instantiate
    from afford.validation import load_state, select_plan, write_json_atomic

    out_path = check_output("-o", output)
    doc = read_extract(extract)
    hyp = find_hypothesis(doc, hyp_id, extract)
    src = f"{extract}: hypothesis {hyp_id}: validation"
    plan = (
        select_plan(hyp["validation"], measure="resistance", source=src)
        if any(
            p.get("measure") == "resistance"
            for p in [hyp["validation"], *(hyp["validation"].get("alternatives") or ())]
        )
        else select_plan(hyp["validation"], measure="displacement", source=src)
    )
    belief = belief_for(load_state(state_path), hyp, plan, state_path)
    used = [u.evidence.direction for u in belief.history if u.evidence.decision == "validated"]
    direction = next((d for d in reversed(used) if d is not None), None)
    try:
        oac = instantiate(hyp, belief, direction=direction)
    except OACRefused as exc:
        print(f"{PROG} oac: {exc.reason}", file=sys.stderr)
        return 1
    oac = _with_robot_fields(oac, doc, hyp)
    text = json.dumps(oac.to_json(), indent=2, allow_nan=False) + "\n"
    if output == "-":
        sys.stdout.write(text)
        return 0
    if out_path is not None:
        write_json_atomic(out_path, oac.to_json())
    e, t = oac.execution, oac.prediction
    lim = "" if e.force_limit_n is None else f", force ≤ {e.force_limit_n:g} N"
    print(
        f"{oac.id}: {e.action} with {' + '.join(e.end_effectors)}{lim}; predicts {t.text}; "
        f"reliability {oac.reliability.mean:.3f} (confidence {oac.confidence:.3f})"
        + (f" -> {out_path}" if out_path is not None else " (not written: give -o OAC.json)")
    )
    return 0


def _with_robot_fields(oac: Any, doc: dict[str, Any], hyp: dict[str, Any]) -> Any:
    """Grasp points and the best base placement, when ``afford extract --robot [--map]`` wrote
    them into the extract JSON (issue 11)."""
    prim = next((p for p in doc.get("primitives", ()) if p.get("id") == hyp.get("primitive")), None)
    grasps = prim.get("grasp_points") if prim else None
    placements = hyp.get("placements") or None
    if not grasps and not placements:
        return oac
    return oac.with_grasp(
        grasp_points=grasps or None, base_placement=placements[0] if placements else None
    )


def _outcome(path: str, success: bool, state_path: str | None) -> int:
    from afford.engine.oac import OAC
    from afford.validation import load_state, read_json, save_state, write_json_atomic

    oac = OAC.from_json(read_json(path), source=path)
    state = load_state(state_path) if state_path else None
    new = oac.with_outcome(success)
    write_json_atomic(path, new.to_json())
    if state is not None and state_path is not None:
        record = {"hypothesis": new.hypothesis, **new.reliability.to_json()}
        save_state(state.with_oac(new.id, record), state_path)
    r0, r1 = oac.reliability, new.reliability
    print(
        f"{new.id}: {'success' if success else 'failure'} recorded; reliability "
        f"{r0.mean:.3f} → {r1.mean:.3f} ({r1.successes} success(es), {r1.failures} failure(s))"
    )
    return 0
