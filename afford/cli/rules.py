"""``afford rules check|fmt|explain`` and ``afford ontology export``.

`register(subparsers)` adds the commands; each sets ``func`` (``args -> int`` exit code) with
``set_defaults``, so the main CLI runs ``sys.exit(args.func(args))``. Errors go to stderr as one
line each (no tracebacks); diagnostics of ``rules check`` go to stdout.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path
from typing import Any

from afford.errors import AffordError
from afford.resources import DEFAULT_RULES


def _out(msg: str) -> None:
    sys.stdout.write(msg + "\n")


def _eout(msg: str) -> None:
    sys.stderr.write(msg + "\n")


def _err(msg: str) -> None:
    _eout(f"afford: error: {msg}")


def _cmd_check(args: argparse.Namespace) -> int:
    from afford.engine import check_rules

    n_err = n_warn = 0
    for path in args.files:
        diags = check_rules(path)
        errors = [d for d in diags if d.severity == "error"]
        warns = [d for d in diags if d.severity == "warning"]
        n_err += len(errors)
        n_warn += len(warns)
        if args.format == "json":
            _out(json.dumps({"file": path, "diagnostics": [d.to_json() for d in diags]}))
            continue
        for d in diags:
            _out(str(d))
        if not diags:
            _out(f"{path}: ok")
    if args.format == "text" and (n_err or n_warn):
        _eout(f"{n_err} error(s), {n_warn} warning(s)")
    return 1 if n_err or (args.strict and n_warn) else 0


def _cmd_fmt(args: argparse.Namespace) -> int:
    from afford.engine import RuleError, format_rules

    changed = failed = 0
    for path in args.files:
        try:
            text = Path(path).read_text(encoding="utf-8")
        except (OSError, UnicodeDecodeError) as exc:
            _err(f"{path}: cannot read: {exc}")
            failed += 1
            continue
        try:
            out = format_rules(text, path)
        except RuleError as exc:
            _eout(exc.render())
            failed += 1
            continue
        if out != text:
            changed += 1
        if args.check:
            if out != text:
                _out(f"would reformat {path}")
        elif args.write:
            if out != text:
                Path(path).write_text(out, encoding="utf-8")
                _out(f"reformatted {path}")
        else:
            sys.stdout.write(out)
    if failed:
        return 2  # unreadable or unparsable input
    return 1 if args.check and changed else 0


def _primitives_from_json(path: str) -> tuple[list[Any], tuple[float, float, float]]:
    from afford.geometry.primitives import Cylinder, Plane, Sphere

    try:
        data = json.loads(Path(path).read_text(encoding="utf-8"))
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise AffordError(f"{path}: cannot read extract JSON: {exc}") from None
    if not isinstance(data, dict) or not str(data.get("schema", "")).startswith("afford.extract/"):
        raise AffordError(f"{path}: not an afford.extract JSON (field `schema`)")
    kinds = {"plane": Plane, "cylinder": Cylinder, "sphere": Sphere}
    prims = []
    items = data.get("primitives", [])
    if not isinstance(items, list):
        raise AffordError(f"{path}: field `primitives`: expected a list")
    for k, item in enumerate(items):
        if not isinstance(item, dict) or not isinstance(item.get("params"), dict):
            raise AffordError(f"{path}: primitives[{k}]: field `params`: expected an object")
        try:
            cls = kinds[item["type"]]
            # the writer stores non-finite numbers as null (strict JSON): read them back as NaN
            params = {k: float("nan") if v is None else v for k, v in item["params"].items()}
            prims.append(cls(id=item["id"], n_points=item["n_points"], **params))
        except KeyError as exc:
            raise AffordError(f"{path}: primitives[{k}]: missing or unknown field {exc}") from None
        except (TypeError, ValueError) as exc:
            first = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
            raise AffordError(f"{path}: primitives[{k}]: {first}") from None
    up = data.get("up", (0.0, 0.0, 1.0))
    try:
        x, y, z = (float(v) for v in up)
    except (TypeError, ValueError):
        raise AffordError(f"{path}: field `up`: expected 3 numbers, got {up!r}"[:200]) from None
    if not all(map(math.isfinite, (x, y, z))) or (x, y, z) == (0.0, 0.0, 0.0):
        raise AffordError(f"{path}: field `up`: expected a finite non-zero vector, got {up!r}")
    return prims, (x, y, z)


def _cmd_explain(args: argparse.Namespace) -> int:
    from afford.engine import EngineInputError, RuleError, explain, load_rules

    try:
        ruleset = load_rules(args.file)
    except RuleError as exc:
        _eout(exc.render())
        return 2
    try:
        if args.scene.endswith(".json"):
            prims, up = _primitives_from_json(args.scene)
        else:
            try:
                from afford.extract import run_extract
            except ImportError as exc:
                _err(
                    f"cannot extract primitives from {args.scene}: afford.extract is not "
                    f"available ({exc}); pass an extract JSON (*.json) instead"
                )
                return 2
            result = run_extract(args.scene, seed=args.seed, up=args.up, scale=args.scale)
            up_attr = getattr(result, "up", None)
            if up_attr is None:  # ExtractResult keeps it on its scene
                up_attr = result.scene.up
            x, y, z = (float(v) for v in up_attr)
            prims, up = list(result.primitives), (x, y, z)
        explanations = explain(ruleset, prims, args.primitive, up=up)
    except (ValueError, OSError, EngineInputError) as exc:
        _err(str(exc))
        return 2
    if args.json:
        _out(json.dumps([e.to_json() for e in explanations], indent=2))
    else:
        prim = next(p for p in prims if p.id == args.primitive)
        _out(f"primitive {args.primitive} ({prim.type}) in {args.scene}, rules {args.file}")
        for e in explanations:
            _out(e.to_text())
    return 0


def _cmd_ontology_export(args: argparse.Namespace) -> int:
    from afford.engine import RuleError, load_rules

    if args.rules:
        path = args.rules
    else:
        from afford.resources import builtin_rules

        path = str(builtin_rules(DEFAULT_RULES))
    try:
        ruleset = load_rules(path)
    except RuleError as exc:
        _eout(exc.render())
        return 2
    ttl = ruleset.ontology.to_turtle()
    if args.output:
        try:
            Path(args.output).write_text(ttl, encoding="utf-8")
        except OSError as exc:
            _err(f"cannot write {args.output}: {exc}")
            return 2
    else:
        sys.stdout.write(ttl)
    return 0


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add ``rules`` (check, fmt, explain) and ``ontology`` (export) to the main CLI."""
    rules = subparsers.add_parser(
        "rules",
        help="check, format and explain affordance rule files",
        description="Affordance rule files (docs/rules.md).",
    )
    rsub = rules.add_subparsers(dest="rules_command", metavar="COMMAND", required=True)

    p = rsub.add_parser(
        "check",
        help="check rule files; exit 1 on errors",
        description="Parse and check rule files (with their includes); print "
        "every diagnostic as file:line:col: severity[code]: message.",
    )
    p.add_argument("files", nargs="+", metavar="FILE")
    p.add_argument("--strict", action="store_true", help="warnings count as errors")
    p.add_argument(
        "--format", choices=("text", "json"), default="text", help="output format (default: text)"
    )
    p.set_defaults(func=_cmd_check)

    p = rsub.add_parser(
        "fmt",
        help="canonical formatting of rule files",
        description="Print rule files in canonical form (comments kept).",
    )
    p.add_argument("files", nargs="+", metavar="FILE")
    mode = p.add_mutually_exclusive_group()
    mode.add_argument(
        "--check",
        action="store_true",
        help="exit 1 if a file is not in canonical form; change nothing",
    )
    mode.add_argument("--write", action="store_true", help="rewrite the files in place")
    p.set_defaults(func=_cmd_fmt)

    p = rsub.add_parser(
        "explain",
        help="why each affordance fired or not on one primitive",
        description="For one primitive of a scene, show each affordance's "
        "conditions with measured value, threshold and margin.",
    )
    p.add_argument("file", metavar="FILE", help="rule file")
    p.add_argument(
        "--scene",
        required=True,
        metavar="S",
        help="extract JSON (*.json) or a scene to run extraction on",
    )
    p.add_argument("--primitive", required=True, type=int, metavar="ID", help="primitive id")
    p.add_argument(
        "--seed",
        type=int,
        default=0,
        metavar="N",
        help="with a cloud SCENE: the extraction seed (use the one of your `afford extract` run)",
    )
    p.add_argument(
        "--up", default=None, metavar="X,Y,Z|auto", help="with a cloud SCENE: up direction"
    )
    p.add_argument(
        "--scale",
        type=float,
        default=None,
        metavar="S",
        help="with a cloud SCENE: file units to metres (0.001 for millimetres)",
    )
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(func=_cmd_explain)

    onto = subparsers.add_parser(
        "ontology",
        help="the affordance taxonomy",
        description="The affordance class hierarchy of a rule file.",
    )
    osub = onto.add_subparsers(dest="ontology_command", metavar="COMMAND", required=True)
    p = osub.add_parser(
        "export",
        help="write the ontology as OWL in Turtle",
        description="Write the classes as OWL (Turtle), below SOMA:Disposition.",
    )
    p.add_argument("-o", "--output", metavar="OUT.ttl", help="output file (default: stdout)")
    p.add_argument(
        "--rules",
        metavar="FILE",
        help=f"rule file defining the classes (default: built-in {DEFAULT_RULES})",
    )
    p.set_defaults(func=_cmd_ontology_export)
