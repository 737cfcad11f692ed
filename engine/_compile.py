"""Compilation of the affordances: clauses into column functions, validation lines into plans.

`Compiler` is the last stage of the checker (`ExprChecker` and `ConditionChecker` type expressions,
`DeclarationChecker` gathers the definitions); `Compiler.run` does the whole check of the
loaded files and returns the `RuleSet` (the caller drops it if any error was reported).
"""

from __future__ import annotations

from typing import TYPE_CHECKING

from . import _ast as syntax
from ._diagnostics import Diagnostic
from ._format import expr_text
from ._gather import DeclarationChecker
from ._loading import SourceFile
from ._model import (
    Columns,
    CompiledClause,
    CompiledFn,
    CompiledValidation,
    Policy,
    RobotProfile,
    RuleSet,
    Trace,
    new_affordance,
    new_clause,
    new_validation,
)
from ._nodes import ERR, Typed, kind_name
from ._ontology import Ontology
from ._props import MEASURE_DIM, SENSE_OPS, STRATEGIES
from ._typecheck import DISPATCH, did_you_mean
from ._units import FORCE, Dim, dim_name

if TYPE_CHECKING:
    import numpy as np


def _constant(value: bool) -> CompiledFn:
    """The function of a clause whose condition is known when compiling: ``value`` for all."""

    def fn(c: Columns, tr: Trace | None) -> np.ndarray:
        import numpy as np

        return np.full(c["n"], value)

    return fn


class Compiler(DeclarationChecker):
    """Checks and compiles every affordance; `run` is the whole check."""

    def __init__(self, files: list[SourceFile], lines, diags: list[Diagnostic]) -> None:
        super().__init__(files, lines, diags)
        # per validation line (by id): its threshold's type and, without `along`, its plan
        self._threshold_t: dict[int, Typed] = {}
        self._validation_cv: dict[int, CompiledValidation] = {}
        self._default_policy: Policy | None = None

    def validation(
        self, v: syntax.Validate, aff: syntax.Affordance, shape: str, onto: Ontology, report: bool
    ) -> CompiledValidation | None:
        """`_validation`; without `along` the result is the same for every shape: built once."""
        if v.along is None and not report:
            cv = self._validation_cv.get(id(v))
            if cv is not None:
                return cv
        cv = self._validation(v, aff, shape, onto, report)
        if v.along is None and cv is not None:
            self._validation_cv[id(v)] = cv
        return cv

    def _validation(
        self, v: syntax.Validate, aff: syntax.Affordance, shape: str, onto: Ontology, report: bool
    ) -> CompiledValidation | None:
        spec = STRATEGIES.get(v.strategy)
        if spec is None:
            if report:
                self.err(
                    v.strategy_span,
                    "unknown-name",
                    f"unknown validation strategy `{v.strategy}` (strategies: "
                    f"{', '.join(STRATEGIES)})",
                )
            return None
        ok = True
        if report:
            if v.action not in spec["actions"]:
                wants = " or ".join(sorted("`" + " and ".join(a) + "`" for a in spec["actions"]))
                self.err(
                    v.action_span,
                    "strategy-mismatch",
                    f"strategy {v.strategy} is {wants}, not `{' and '.join(v.action)}`",
                )
                ok = False
            if v.measure != spec["measure"]:
                if v.measure in MEASURE_DIM:
                    self.err(
                        v.measure_span,
                        "strategy-mismatch",
                        f"strategy {v.strategy} measures {spec['measure']}, not {v.measure}",
                    )
                else:
                    self.err(
                        v.measure_span,
                        "unknown-name",
                        f"unknown measure `{v.measure}` (measures: resistance, "
                        "displacement)" + did_you_mean(v.measure, MEASURE_DIM),
                    )
                ok = False
            sense = spec["sense"]
            if spec["measure"] == "resistance" and v.op not in SENSE_OPS[sense]:
                want = ">=" if sense == "resist" else "<="
                what = (
                    "must resist (resistance >= ϑ)"
                    if sense == "resist"
                    else "must give way (resistance <= ϑ)"
                )
                self.err(
                    v.span,
                    "strategy-mismatch",
                    f"strategy {v.strategy}: the object {what}; use `{want}`, not `{v.op}`",
                )
                ok = False
            if spec["measure"] == "displacement" and v.op not in (">=", ">"):
                self.err(
                    v.span,
                    "strategy-mismatch",
                    f"strategy 3 checks the object moved: use `displacement >= ...`, not `{v.op}`",
                )
                ok = False
            allowed = onto.validated_by(aff.name)
            if allowed and v.strategy not in allowed:
                owner = onto.validated_by_owner(aff.name)
                kind = (
                    "resist"
                    if all(STRATEGIES[s]["sense"] == "resist" for s in allowed)
                    else "give way"
                )
                does = "tests that it gives way" if sense == "give" else "tests that it resists"
                self.err(
                    v.strategy_span,
                    "strategy-mismatch",
                    f"`{aff.name}` is a {owner} affordance, validated by "
                    f"{' or '.join(allowed)} (it must {kind}); {v.strategy} {does}",
                )
                ok = False
        thr = self._threshold_t.get(id(v))
        if thr is None:  # the same for every shape of the affordance
            thr = self._threshold_t[id(v)] = self.typed(v.threshold, None, "a validation threshold")
        if thr.kind == "err":
            return None
        want_dim = MEASURE_DIM.get(spec["measure"], FORCE)
        if thr.kind != "qty" or thr.dim != want_dim:
            if report:
                self.err(
                    v.threshold.span,
                    "unit-mismatch",
                    f"{spec['measure']} is {dim_name(want_dim)} but "
                    f"`{expr_text(v.threshold)}` is {kind_name(thr)}",
                )
            return None
        along = None
        if v.along is not None:
            t = self.typed(v.along, shape, f"`along` of the {shape} clause")
            if t.kind == "err":
                return None
            if t.kind != "vec":
                if report:
                    self.err(
                        v.along.span,
                        "type-mismatch",
                        f"`along` takes a direction; `{expr_text(v.along)}` is {kind_name(t)}",
                    )
                return None
            along = t.run
        if not ok:
            return None
        return new_validation(
            v.strategy,
            " and ".join(v.action),
            None if v.along is None else expr_text(v.along),
            along,
            v.measure,
            v.op,
            float(thr.const),
            thr.dim,
            f"{v.span.file}:{v.span.line}",
        )

    def compile_affordances(self, onto: Ontology, default_conf: list[syntax.Confidence]):
        out = []
        n_active = len(self.affordances)
        # replaced affordances are checked too (their file must stay valid, their constants
        # count as used) but are not part of the rule set
        for k, (aff, _f) in enumerate([*self.affordances, *self.replaced]):
            clauses: dict[str, CompiledClause] = {}
            confs: list[syntax.Confidence] = []
            validates: list[syntax.Validate] = []
            clause_items: list[syntax.Clause] = []
            for it in aff.items:
                if isinstance(it, syntax.Clause):
                    clause_items.append(it)
                elif isinstance(it, syntax.Validate):
                    validates.append(it)
                else:
                    confs.append(it)
            clause_shapes = [it.shape for it in clause_items]
            if len(confs) > 1:
                self.err(
                    confs[1].span,
                    "duplicate-definition",
                    f"affordance `{aff.name}` has two confidence lines",
                )
            if confs:
                policy = self.policy([*default_conf, confs[0]], confs[0].span)
            elif self._default_policy is not None:  # the file's default, already checked
                policy = self._default_policy
            else:
                n_diags = len(self.diags)
                policy = self.policy(default_conf, aff.name_span)
                if len(self.diags) == n_diags:  # a faulty default is reported at each affordance
                    self._default_policy = policy
            for v in validates:
                for s in v.shapes or ():
                    if s not in clause_shapes:
                        self.err(
                            v.span,
                            "wrong-shape",
                            f"`validate ... on {s}` but `{aff.name}` has no {s} clause",
                        )
            reported: set[int] = set()
            for it in clause_items:
                if it.shape in clauses:
                    self.err(
                        it.span,
                        "duplicate-definition",
                        f"affordance `{aff.name}` has two {it.shape} clauses; join them with `or`",
                    )
                    continue
                self.leaves = []
                self.negated = False
                t = DISPATCH[type(it.cond)](
                    self, it.cond, it.shape, f"the {it.shape} clause of `{aff.name}`"
                )
                leaves = tuple(self.leaves)
                self.leaves = None
                if t.kind not in ("bool", "err"):
                    self.err(
                        it.cond.span,
                        "type-mismatch",
                        f"a clause needs a condition; `{expr_text(it.cond)}` is {kind_name(t)}",
                    )
                    t = ERR
                vals = []
                for v in validates:
                    if v.shapes is not None and it.shape not in v.shapes:
                        continue
                    cv = self.validation(v, aff, it.shape, onto, report=id(v) not in reported)
                    reported.add(id(v))
                    if cv is not None:
                        vals.append(cv)
                if not any(v.shapes is None or it.shape in v.shapes for v in validates):
                    self.warn(
                        it.span,
                        "missing-validation",
                        f"the {it.shape} clause of `{aff.name}` has no `validate` line",
                    )
                if t.kind == "err":
                    continue
                fn: CompiledFn = _constant(bool(t.const)) if t.is_const else t.run
                clauses[it.shape] = new_clause(
                    it.shape,
                    fn,
                    leaves,
                    f"{it.span.file}:{it.span.line}",
                    it.cond,
                    tuple(vals),
                    None,
                )
            for v in validates:  # validate lines of an affordance without clauses
                if id(v) not in reported:
                    self.validation(v, aff, "plane", onto, report=True)
            if k < n_active:
                out.append(
                    new_affordance(
                        aff.name, aff.parent, clauses, policy, f"{aff.span.file}:{aff.span.line}"
                    )
                )
        return tuple(out)

    def run(self, root_display: str) -> RuleSet:
        self.gather()
        onto = self.check_ontology()
        default_conf = [self.confidence[0]] if self.confidence else []
        affordances = self.compile_affordances(onto, default_conf)
        if default_conf and not affordances:
            self.policy(default_conf, default_conf[0].span)
        consts: dict[str, tuple[float, Dim]] = {}
        for name, d in self.consts.items():
            was_used = d.used
            t = self.const_value(name, d.node.name_span)
            d.used = was_used
            if t.kind == "qty":
                consts[name] = (float(t.const), t.dim)
        for name, d in self.consts.items():
            if not d.used:
                self.warn(d.node.name_span, "unused-const", f"constant `{name}` is never used")
        robot_q: dict[str, tuple[float, Dim]] = {}
        texts: dict[str, str] = {}
        lists: dict[str, tuple[tuple[str, str], ...]] = {}
        if self.robot is not None:
            seen: set[str] = set()
            for it in self.robot.items:
                if it.name in seen:
                    self.err(
                        it.span, "duplicate-definition", f"robot field `{it.name}` given twice"
                    )
                    continue
                seen.add(it.name)
                if isinstance(it.value, str):  # kind "string"
                    texts[it.name] = it.value
                elif isinstance(it.value, tuple):  # kind "list"
                    lists[it.name] = it.value
                else:
                    t = self.robot_value(syntax.Attr("robot", it.name, it.span))
                    if t.kind == "qty":
                        robot_q[it.name] = (float(t.const), t.dim)
        robot = RobotProfile(self.robot.name if self.robot else None, robot_q, texts, lists)
        return RuleSet(
            root_display,
            tuple(f.display for f in self.files),
            affordances,
            onto,
            robot,
            consts,
        )
