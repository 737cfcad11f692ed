"""The affordance taxonomy: classes from rule files, queries, and a Turtle (OWL) export.

Alignment with SOMA (the KnowRob upper ontology): an affordance of this engine is a property of
an object, the disposition of a primitive to take part in an action (Support, Push...), so the
root `afford:Affordance` is declared a subclass of `SOMA:Disposition`; `SOMA:Affordance`
(the relation between bearer, trigger and task) is referenced with `rdfs:seeAlso`. Body part,
hand count, enabled action, shapes and validation strategies are annotation properties, so OWL
reasoners load the file as a plain class hierarchy.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

AFFORD_IRI = "https://w3id.org/afford/ontology#"
SOMA_IRI = "http://www.ease-crc.org/ont/SOMA.owl#"


@dataclass(frozen=True)
class ClassInfo:
    """One class: name, parent (None for a root), attributes, where it was declared."""

    name: str
    parent: str | None
    attrs: dict[str, Any]
    source: str
    shapes: tuple[str, ...] = ()  # affordances only: shapes with a clause
    is_affordance: bool = False


@dataclass(frozen=True)
class Ontology:
    """Class hierarchy queried by name."""

    classes: dict[str, ClassInfo] = field(default_factory=dict)

    def __contains__(self, name: object) -> bool:
        return name in self.classes

    def ancestors(self, name: str) -> list[str]:
        """Parents of ``name``, nearest first (KeyError for an unknown class)."""
        out, cur = [], self.classes[name].parent
        while cur is not None and cur in self.classes and cur not in out:
            out.append(cur)
            cur = self.classes[cur].parent
        return out

    def subclasses(self, name: str, *, transitive: bool = True) -> list[str]:
        """Classes below ``name`` (direct children only if ``transitive=False``), sorted."""
        if name not in self.classes:
            raise KeyError(name)
        if not transitive:
            return sorted(c for c, info in self.classes.items() if info.parent == name)
        return sorted(c for c in self.classes if name in self.ancestors(c))

    def affordances_for(self, shape: str) -> list[str]:
        """Affordances with a clause for ``shape`` (plane, cylinder, sphere), in class order."""
        return [
            c for c, info in self.classes.items() if info.is_affordance and shape in info.shapes
        ]

    def attribute(self, name: str, key: str) -> Any:
        """``key`` of class ``name``, inherited from the nearest ancestor that sets it."""
        for c in [name, *self.ancestors(name)]:
            if key in self.classes[c].attrs:
                return self.classes[c].attrs[key]
        return None

    def validated_by(self, name: str) -> tuple[str, ...]:
        """Strategies allowed for ``name`` (inherited ``validated_by``), empty if unrestricted."""
        if name not in self.classes:
            return ()
        return tuple(self.attribute(name, "validated_by") or ())

    def validated_by_owner(self, name: str) -> str:
        """The class that sets the ``validated_by`` inherited by ``name``."""
        for c in [name, *self.ancestors(name)]:
            if "validated_by" in self.classes[c].attrs:
                return c
        return name

    def to_turtle(self) -> str:
        """OWL classes in Turtle, aligned with SOMA (see module docstring)."""
        out = [
            f"@prefix afford: <{AFFORD_IRI}> .",
            f"@prefix SOMA: <{SOMA_IRI}> .",
            "@prefix owl: <http://www.w3.org/2002/07/owl#> .",
            "@prefix rdfs: <http://www.w3.org/2000/01/rdf-schema#> .",
            "@prefix xsd: <http://www.w3.org/2001/XMLSchema#> .",
            "",
            "<https://w3id.org/afford/ontology> a owl:Ontology ;",
            '    rdfs:label "afford affordance taxonomy"@en ;',
            "    rdfs:seeAlso <http://www.ease-crc.org/ont/SOMA.owl> .",
            "",
        ]
        props = {
            "bodyPart": "body part that makes contact",
            "handsRequired": "number of hands the action needs",
            "enables": "action the affordance enables",
            "primitiveShape": "primitive shape with a rule for this affordance",
            "validationStrategy": "validation strategy of Kaiser et al. 2015, Table I",
            "definedIn": "rule file and line that declares the class",
        }
        for p, doc in props.items():
            out.append(f"afford:{p} a owl:AnnotationProperty ;")
            out.append(f'    rdfs:comment "{_esc(doc)}"@en .')
        out.append("")
        for name, info in self.classes.items():
            parent = f"afford:{info.parent}" if info.parent else "SOMA:Disposition"
            lines = [
                f"afford:{name} a owl:Class",
                f"rdfs:subClassOf {parent}",
                f'rdfs:label "{_esc(info.attrs.get("label", name))}"@en',
            ]
            if info.parent is None:
                lines.append("rdfs:seeAlso SOMA:Affordance")
            if "comment" in info.attrs:
                lines.append(f'rdfs:comment "{_esc(info.attrs["comment"])}"@en')
            if "body_part" in info.attrs:
                lines.append(f'afford:bodyPart "{_esc(info.attrs["body_part"])}"')
            if "hands" in info.attrs:
                lines.append(f'afford:handsRequired "{int(info.attrs["hands"])}"^^xsd:integer')
            if "enables" in info.attrs:
                lines.append(f'afford:enables "{_esc(info.attrs["enables"])}"')
            lines += [f'afford:primitiveShape "{s}"' for s in info.shapes]
            lines += [
                f'afford:validationStrategy "{s}"' for s in info.attrs.get("validated_by", ())
            ]
            lines.append(f'afford:definedIn "{_esc(info.source)}"')
            out.append(lines[0] + " ;")
            out += [f"    {ln} ;" for ln in lines[1:-1]]
            out.append(f"    {lines[-1]} .")
            out.append("")
        return "\n".join(out).rstrip("\n") + "\n"


def _esc(text: object) -> str:
    return str(text).replace("\\", "\\\\").replace('"', '\\"').replace("\n", "\\n")
