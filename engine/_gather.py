"""Declarations across the loaded files: constants, overrides, the robot, classes, confidence.

`DeclarationChecker.gather` walks the files in include order and keeps one definition of each
name, deciding which file's definition wins (an ``override`` must be in a file that includes
the definition; the robot block and default confidence of the file closest to the root win).
`check_ontology` then builds the class hierarchy, `policy` a confidence policy.
"""

from __future__ import annotations

from typing import Any

from . import _ast as syntax
from ._conditions import ConditionChecker
from ._diagnostics import Diagnostic
from ._loading import SourceFile
from ._model import Policy
from ._ontology import ClassInfo, Ontology
from ._props import STRATEGIES
from ._typecheck import _ConstDef, did_you_mean

CLASS_ATTRS = {
    "label": str,
    "body_part": str,
    "hands": int,
    "enables": str,
    "validated_by": str,
    "comment": str,
}
CONFIDENCE_KEYS = ("prior", "validated", "refuted")
DEFAULT_CONFIDENCE = {"prior": 0.5, "validated": 0.9, "refuted": 0.1}


class DeclarationChecker(ConditionChecker):
    """Gathers the statements of every file; checks the ontology and confidence policies."""

    def __init__(self, files: list[SourceFile], lines, diags: list[Diagnostic]) -> None:
        super().__init__(files, lines, diags)
        self.classes: dict[str, tuple[syntax.ClassDecl, SourceFile]] = {}
        self.affordances: list[tuple[syntax.Affordance, SourceFile]] = []
        self._aff_by_name: dict[str, syntax.Affordance] = {}
        self._aff_file: dict[str, SourceFile] = {}
        # affordances replaced by `override affordance` / `drop affordance` (and overrides
        # replaced by a file closer to the root): checked like the others, left out of the rule set
        self.replaced: list[tuple[syntax.Affordance, SourceFile]] = []
        self.confidence: tuple[syntax.Confidence, SourceFile] | None = None

    def gather(self) -> None:
        overrides: list[tuple[syntax.Override, SourceFile]] = []
        replacements: list[tuple[syntax.Affordance | syntax.DropAffordance, SourceFile]] = []
        for f in self.files:
            robots_here = 0
            conf_here = 0
            for st in f.ast.statements:
                if isinstance(st, syntax.Const):
                    prev = self.consts.get(st.name)
                    if prev is not None:
                        self.err(
                            st.name_span,
                            "duplicate-definition",
                            f"constant `{st.name}` is already defined at "
                            f"{self._where(prev.node.span)}; use `override {st.name} = ...` "
                            "in the including file to change it",
                        )
                    else:
                        self.consts[st.name] = _ConstDef(st, f)
                elif isinstance(st, syntax.Override):
                    overrides.append((st, f))
                elif isinstance(st, syntax.Robot):
                    robots_here += 1
                    if robots_here > 1:
                        self.err(
                            st.span,
                            "duplicate-definition",
                            f"second robot block in {f.display}; a file has one robot",
                        )
                    elif (
                        self.robot is not None
                        and self.robot_file is not None
                        and (self.robot_file.key not in f.closure)
                    ):
                        self.err(
                            st.span,
                            "duplicate-definition",
                            f"robot `{st.name}` conflicts with robot `{self.robot.name}` "
                            f"at {self._where(self.robot.span)} (neither file includes "
                            "the other)",
                        )
                    else:
                        self.robot, self.robot_file = st, f
                elif isinstance(st, syntax.Confidence):
                    conf_here += 1
                    if conf_here > 1 or (
                        self.confidence is not None
                        and self.confidence[1].key not in f.closure
                        and self.confidence[1] is not f
                    ):
                        self.err(
                            st.span,
                            "duplicate-definition",
                            "default confidence policy defined twice",
                        )
                    else:
                        self.confidence = (st, f)
                elif isinstance(st, syntax.ClassDecl):
                    if st.name in self.classes:
                        first = self.classes[st.name][0]
                        self.err(
                            st.name_span,
                            "duplicate-definition",
                            f"class `{st.name}` is already defined at {self._where(first.span)}",
                        )
                    else:
                        self.classes[st.name] = (st, f)
                elif isinstance(st, syntax.Affordance) and not st.replaces:
                    dup = self._aff_by_name.get(st.name)
                    if dup is not None:
                        hint = ""
                        if self._aff_file[st.name].key in f.closure:
                            hint = f"; use `override affordance {st.name} ...` to replace it"
                        self.err(
                            st.name_span,
                            "duplicate-definition",
                            f"affordance `{st.name}` is already defined at "
                            f"{self._where(dup.span)}{hint}",
                        )
                    else:
                        self.affordances.append((st, f))
                        self._aff_by_name[st.name] = st
                        self._aff_file[st.name] = f
                elif isinstance(st, (syntax.Affordance, syntax.DropAffordance)):
                    replacements.append((st, f))
        for ov, f in overrides:
            d = self.consts.get(ov.name)
            previous = None  # set together with its file
            if d is not None and d.override is not None and d.override_file is not None:
                previous = (d.override, d.override_file)
            if self._may_replace(
                f"`override {ov.name}`",
                "constant",
                ov.name,
                ov.name_span,
                f,
                None if d is None else (d.node, d.file),
                previous,
                self.consts,
                f"`{ov.name}` is already overridden",
            ):
                assert d is not None  # _may_replace is False without a definition
                d.override, d.override_file = ov, f
        self._replace_affordances(replacements)

    def _may_replace(
        self,
        what: str,
        noun: str,
        name: str,
        span: syntax.Span,
        file: SourceFile,
        definition: tuple[Any, SourceFile] | None,
        previous: tuple[Any, SourceFile] | None,
        names,
        already: str,
    ) -> bool:
        """Whether ``what`` in ``file`` may replace the ``definition`` of ``name`` (reported if
        not): it must come from a file that includes the definition, and a ``previous``
        replacement must be in a file ``file`` includes (the one closer to the root wins)."""
        if definition is None:
            self.err(
                span,
                "bad-override",
                f"{what}: no included file defines {noun} `{name}`" + did_you_mean(name, names),
            )
            return False
        node, defined_in = definition
        if defined_in is file:
            self.err(
                span,
                "bad-override",
                f"{what}: `{name}` is defined in this file ({self._where(node.span)}); "
                f"edit the {noun} instead",
            )
            return False
        if defined_in.key not in file.closure:
            self.err(
                span,
                "bad-override",
                f"{what} must be in a file that includes {defined_in.display}, where it is "
                f"defined; edit the {noun} instead",
            )
            return False
        if previous is not None and (previous[1] is file or previous[1].key not in file.closure):
            self.err(span, "duplicate-definition", f"{already} at {self._where(previous[0].span)}")
            return False
        return True

    def _replace_affordances(
        self, replacements: list[tuple[syntax.Affordance | syntax.DropAffordance, SourceFile]]
    ) -> None:
        """Apply ``override affordance`` and ``drop affordance`` (files in include order).

        Like a constant's ``override``: the statement must be in a file that includes the one
        defining the affordance, and of two replacements the one in the including file wins
        (two in files that do not include each other are an error). An override takes the
        place of the affordance it replaces in the rule set's order.
        """
        latest: dict[str, tuple[syntax.Affordance | syntax.DropAffordance, SourceFile]] = {}
        for st, f in replacements:
            what = "drop" if isinstance(st, syntax.DropAffordance) else "override"
            prev = latest.get(st.name)
            base = self._aff_by_name.get(st.name)
            dropped = prev is not None and isinstance(prev[0], syntax.DropAffordance)
            done = "dropped" if dropped else "overridden"
            if not self._may_replace(
                f"`{what} affordance {st.name}`",
                "affordance",
                st.name,
                st.name_span,
                f,
                None if base is None else (base, self._aff_file[st.name]),
                prev,
                self._aff_by_name,
                f"affordance `{st.name}` is already {done}",
            ):
                continue
            if prev is not None and isinstance(prev[0], syntax.Affordance):
                self.replaced.append((prev[0], prev[1]))
            latest[st.name] = (st, f)
        if not latest:
            return
        active: list[tuple[syntax.Affordance, SourceFile]] = []
        for aff, f in self.affordances:
            rep = latest.get(aff.name)
            if rep is None:
                active.append((aff, f))
                continue
            self.replaced.append((aff, f))
            if isinstance(rep[0], syntax.Affordance):
                active.append((rep[0], rep[1]))
        self.affordances = active

    def check_ontology(self) -> Ontology:
        infos: dict[str, ClassInfo] = {}
        for name, (decl, _f) in self.classes.items():
            attrs: dict[str, Any] = {}
            for at in decl.attrs or ():
                if at.name in attrs:
                    self.err(
                        at.span,
                        "duplicate-definition",
                        f"attribute `{at.name}` of class `{name}` given twice",
                    )
                    continue
                want = CLASS_ATTRS.get(at.name)
                if want is None:
                    self.err(
                        at.span,
                        "unknown-name",
                        f"unknown class attribute `{at.name}` (attributes: "
                        f"{', '.join(CLASS_ATTRS)})" + did_you_mean(at.name, CLASS_ATTRS),
                    )
                    continue
                if want is str and not isinstance(at.value, str):
                    self.err(
                        at.span,
                        "type-mismatch",
                        f"class attribute `{at.name}` is text; "
                        f'write it in quotes: {at.name} = "..."',
                    )
                    continue
                if want is int and (
                    isinstance(at.value, str) or at.value != int(at.value) or at.value < 0
                ):
                    self.err(
                        at.span,
                        "type-mismatch",
                        f"class attribute `{at.name}` is a whole number >= 0",
                    )
                    continue
                value: float | str | tuple[str, ...] = int(at.value) if want is int else at.value
                if at.name == "validated_by":
                    strategies = tuple(s.strip() for s in str(value).split(",") if s.strip())
                    bad = [s for s in strategies if s not in STRATEGIES]
                    if bad:
                        self.err(
                            at.span,
                            "unknown-name",
                            f"unknown validation strategy `{bad[0]}` (strategies: "
                            f"{', '.join(STRATEGIES)})",
                        )
                        continue
                    value = strategies
                attrs[at.name] = value
            infos[name] = ClassInfo(name, decl.parent, attrs, f"{decl.span.file}:{decl.span.line}")
        for name, (decl, _f) in self.classes.items():
            if decl.parent is not None and decl.parent not in self.classes:
                self.err(
                    decl.parent_span,
                    "unknown-name",
                    f"class `{name}`: unknown parent class `{decl.parent}`"
                    + did_you_mean(decl.parent, self.classes),
                )
                infos[name] = ClassInfo(name, None, infos[name].attrs, infos[name].source)
        # cycles
        for name in list(infos):
            seen: list[str] = []
            cur: str | None = name
            while cur is not None and cur in infos:
                if cur in seen:
                    decl = self.classes[name][0]
                    if name == seen[0]:
                        self.err(
                            decl.name_span,
                            "cyclic-definition",
                            f"class `{name}` is its own ancestor: " + " -> ".join([*seen, cur]),
                        )
                    infos[name] = ClassInfo(name, None, infos[name].attrs, infos[name].source)
                    break
                seen.append(cur)
                cur = infos[cur].parent
        aff_names = {a.name for a, _ in [*self.affordances, *self.replaced]}
        n_active = len(self.affordances)
        for k, (aff, _f) in enumerate([*self.affordances, *self.replaced]):
            same_name = self.classes.get(aff.name)  # a class the affordance declares again
            if aff.parent not in self.classes and aff.parent not in aff_names:
                hint = did_you_mean(aff.parent, self.classes)
                if not self.classes:
                    hint += ' (no classes are defined: include "ontology.aff"?)'
                self.err(
                    aff.parent_span,
                    "unknown-name",
                    f"affordance `{aff.name}`: unknown class `{aff.parent}`" + hint,
                )
            if same_name is not None and same_name[0].parent != aff.parent:
                self.err(
                    aff.parent_span,
                    "parent-mismatch",
                    f"affordance `{aff.name}` is declared `is {aff.parent}` but class "
                    f"`{aff.name}` has parent `{same_name[0].parent}` at "
                    f"{self._where(same_name[0].span)}",
                )
            if k >= n_active:  # replaced: checked, but not a class of this rule set
                continue
            shapes = tuple(it.shape for it in aff.items if isinstance(it, syntax.Clause))
            base = infos.get(aff.name)
            attrs = dict(base.attrs) if base else {}
            infos[aff.name] = ClassInfo(
                aff.name, aff.parent, attrs, f"{aff.span.file}:{aff.span.line}", shapes, True
            )
        return Ontology(infos)

    def policy(self, items: list[syntax.Confidence], where: syntax.Span) -> Policy:
        values = dict(DEFAULT_CONFIDENCE)
        for conf in items:
            seen: set[str] = set()
            for it in conf.items:
                if it.key not in CONFIDENCE_KEYS:
                    self.err(
                        it.span,
                        "unknown-name",
                        f"unknown confidence key `{it.key}` (keys: prior, validated, refuted)"
                        + did_you_mean(it.key, CONFIDENCE_KEYS),
                    )
                    continue
                if it.key in seen:
                    self.err(it.span, "duplicate-definition", f"`{it.key}` given twice")
                    continue
                seen.add(it.key)
                if not 0.0 <= it.value <= 1.0:
                    self.err(it.span, "bad-confidence", f"`{it.key} = {it.text}` is outside [0, 1]")
                    continue
                values[it.key] = it.value
        p = Policy(values["prior"], values["validated"], values["refuted"])
        if not p.refuted < p.prior < p.validated:
            self.err(
                where,
                "bad-confidence",
                f"confidence policy needs refuted < prior < validated; got refuted = "
                f"{p.refuted:g}, prior = {p.prior:g}, validated = {p.validated:g}",
            )
        return p
