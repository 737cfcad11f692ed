"""Run the case files that sit beside the rule files (``rules/**/*_test.yaml``)."""

from __future__ import annotations

import pytest
import yaml
from afford.engine import explain, load_rules
from afford.geometry.primitives import Cylinder, Plane, Sphere
from engine_helpers import RULES

DEFAULTS = {"n_points": 100, "rms": 0.0, "seed": 0}
TYPES = {"plane": Plane, "cylinder": Cylinder, "sphere": Sphere}


def _primitive(spec: dict):
    spec = dict(spec)
    kind = spec.pop("type")
    if kind == "plane":
        n = spec["normal"]
        spec.setdefault(
            "axes",
            [[1, 0, 0], [0, 1, 0]] if abs(n[2]) > 0.9 else [[abs(n[1]), abs(n[0]), 0], [0, 0, 1]],
        )
        spec.setdefault("offset", 0.0)
        spec.setdefault("centroid", [0.0, 0.0, spec.get("height", 0.0)])
    else:
        spec.setdefault("center", [0.0, 0.0, spec.get("height", 0.0)])
    return TYPES[kind](id=0, **DEFAULTS, **spec)


def _cases():
    for path in sorted(RULES.rglob("*_test.yaml")):
        suite = yaml.safe_load(path.read_text())
        for case in suite["cases"]:
            yield pytest.param(path.parent / suite["rules"], case, id=f"{path.name}:{case['name']}")


def test_every_rule_file_with_affordances_has_a_suite():
    suites = {p.name for p in RULES.rglob("*_test.yaml")}
    for aff in [RULES / "table1.aff", RULES / "whole_body.aff", *RULES.glob("robots/*.aff")]:
        assert f"{aff.stem}_test.yaml" in suites, aff


@pytest.mark.parametrize(("rules", "case"), list(_cases()))
def test_case(rules, case):
    ruleset = load_rules(rules)
    prim = _primitive(case["primitive"])
    extra = {k: [v] for k, v in (case.get("extra") or {}).items()}
    expl = explain(ruleset, [prim], 0, up=case.get("up", (0, 0, 1)), extra=extra)
    fired = {e.affordance for e in expl if e.fired}
    why = "\n".join(e.to_text() for e in expl)
    for a in case.get("expect", []):
        assert a in fired, f"{case['name']}: expected {a}\n{why}"
    for a in case.get("expect_not", []):
        assert a not in fired, f"{case['name']}: did not expect {a}\n{why}"
