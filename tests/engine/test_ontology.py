"""Ontology queries and the Turtle export."""

from __future__ import annotations

import re

import pytest
from afford.engine import load_rules, load_rules_text
from engine_helpers import PRELUDE, RULES

RS = load_rules(RULES / "whole_body.aff")  # our rules: Push also on cylinders and spheres
ONTO = RS.ontology


def test_queries():
    assert ONTO.subclasses("Stabilization") == ["Hold", "Lean", "Support"]
    assert ONTO.subclasses("Manipulation") == ["Grasp", "Lift", "Push"]
    assert ONTO.subclasses("Affordance", transitive=False) == ["Manipulation", "Stabilization"]
    assert len(ONTO.subclasses("Affordance")) == 8
    assert ONTO.ancestors("Lift") == ["Manipulation", "Affordance"]
    assert ONTO.ancestors("Affordance") == []
    assert ONTO.affordances_for("plane") == ["Support", "Lean", "Grasp", "Push", "Lift"]
    assert ONTO.affordances_for("cylinder") == ["Hold", "Grasp", "Push", "Lift"]
    assert ONTO.affordances_for("sphere") == ["Grasp", "Push", "Lift"]
    assert ONTO.attribute("Lift", "hands") == 2
    assert ONTO.attribute("Support", "validated_by") == ("1a", "2a")
    with pytest.raises(KeyError):
        ONTO.ancestors("Fly")


def test_affordance_without_class_declaration_becomes_a_class():
    rs = load_rules_text(
        PRELUDE + "affordance Kick is Manipulation { sphere: true\n"
        "  validate 3: push, displacement >= 1 cm }",
        "t.aff",
    )
    assert rs.ontology.ancestors("Kick") == ["Manipulation", "Affordance"]
    assert rs.ontology.affordances_for("sphere") == ["Kick"]


def test_turtle_is_plausible():
    ttl = ONTO.to_turtle()
    prefixes = dict(re.findall(r"^@prefix (\w+): <([^>]+)> \.$", ttl, re.M))
    assert prefixes["SOMA"] == "http://www.ease-crc.org/ont/SOMA.owl#"
    assert {"afford", "owl", "rdfs", "xsd"} <= set(prefixes)
    body = [b for b in ttl.split("\n\n") if b.strip() and not b.startswith("@prefix")]
    for block in body:
        lines = block.strip().splitlines()
        for ln in lines:
            for used in re.findall(r"\b(\w+):\w", ln.split('"')[0]):
                if used not in ("http", "https"):
                    assert used in prefixes, (used, ln)
        # statements: every subject's last line ends with ' .', the others with ' ;' or ' .'
        ends = [ln.rstrip()[-2:] for ln in lines]
        assert all(e in (" ;", " .") for e in ends), block
        assert ends[-1] == " ."
        assert ttl.count('"') % 2 == 0
    assert "afford:Affordance a owl:Class ;\n    rdfs:subClassOf SOMA:Disposition ;" in ttl
    assert "afford:Push a owl:Class ;\n    rdfs:subClassOf afford:Manipulation ;" in ttl
    assert 'afford:handsRequired "2"^^xsd:integer' in ttl
    for name in ONTO.classes:
        assert f"afford:{name} a owl:Class" in ttl


def test_turtle_escapes_backslashes():
    from afford.engine._ontology import _esc

    # rule-file strings cannot hold quotes or newlines, but a path can hold a backslash

    assert _esc('a "b" \\ c\nd') == 'a \\"b\\" \\\\ c\\nd'
