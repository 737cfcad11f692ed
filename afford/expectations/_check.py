"""Checking expectations against one scene's primitives and the hypotheses a rule set made.

Semantics (``docs/testing-rules.md``):

- a class name means that class and all its subclasses (``afford.engine.Ontology``);
- ``must: [C]``: with ``match: any`` (default) at least one selected primitive has a hypothesis
  of C (with confidence >= ``min_confidence``), with ``match: all`` every one does;
- ``must_not: [C]``: no selected primitive has one, except for classes listed in ``may``
  (``must_not: [Manipulation], may: [Grasp]``: nothing but Grasp);
- ``count``: the selected primitives with a hypothesis of ``with`` (all selected without it)
  number at least ``at_least`` and at most ``at_most``;
- a ``select`` that matches nothing fails on its own (kind ``no-match``), as does a ``count``
  that needs at least one;
- ``xfail: reason``: a failure is reported as ``xfailed``; a pass as ``xpassed``, which fails
  the run so that a stale ``xfail`` is removed.
"""

from __future__ import annotations

from collections.abc import Callable, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ._errors import ExpectationError
from ._schema import Expectation, ExpectFile
from ._select import Inliers, describe, near_misses, select
from ._yaml import did_you_mean

__all__ = ["Result", "SceneFacts", "check_file", "class_names_ok"]

MAX_SHOWN = 3
"""Primitives shown per failing expectation."""


@dataclass(frozen=True)
class Result:
    """The outcome of one expectation.

    ``outcome``: ``passed``, ``failed``, ``xfailed`` or ``xpassed``; ``kind`` says why it did not
    pass (``no-match``, ``missing``, ``low-confidence``, ``forbidden``, ``count``). ``tallies``
    are ``(class, tp|fn|fp|tn)`` pairs for the per-affordance precision and recall.
    """

    file: str
    name: str
    line: int
    outcome: str
    kind: str | None = None
    message: str = ""
    details: tuple[str, ...] = ()
    primitives: tuple[int, ...] = ()
    conditions: tuple[dict[str, Any], ...] = ()
    xfail: str | None = None
    tallies: tuple[tuple[str, str], ...] = ()

    @property
    def bad(self) -> bool:
        """Counts as a failure of the run."""
        return self.outcome in ("failed", "xpassed")

    def to_json(self) -> dict[str, Any]:
        return {
            "name": self.name,
            "line": self.line,
            "outcome": self.outcome,
            "kind": self.kind,
            "message": self.message,
            "details": list(self.details),
            "primitives": list(self.primitives),
            "conditions": list(self.conditions),
            "xfail": self.xfail,
        }


@dataclass
class SceneFacts:
    """What checks read from one scene: primitives, up, hypotheses, rule set, inliers."""

    primitives: Sequence[Any]
    up: np.ndarray
    hypotheses: Sequence[Any]
    ruleset: Any
    inliers: Inliers | None = None
    by_primitive: dict[int, list[Any]] = field(default_factory=dict)
    _explained: dict[int, list[Any]] = field(default_factory=dict)

    def __post_init__(self) -> None:
        for h in self.hypotheses:
            self.by_primitive.setdefault(int(h.primitive), []).append(h)

    def expand(self, name: str) -> set[str]:
        """``name`` and every subclass of it."""
        onto = self.ruleset.ontology
        return {name, *onto.subclasses(name)} if name in onto else {name}

    def explain(self, pid: int) -> list[Any]:
        if pid not in self._explained:
            from afford.engine import explain

            self._explained[pid] = explain(self.ruleset, self.primitives, pid, up=self.up)
        return self._explained[pid]


def class_names_ok(ef: ExpectFile, ruleset: Any) -> None:
    """Every class an expectation names exists in the rule set's ontology."""
    known = sorted(ruleset.ontology.classes)
    for exp in ef.expectations:
        named = [("must", n) for n in exp.must] + [("may", n) for n in exp.may]
        named += [("must_not", n) for n in exp.must_not]
        if exp.count is not None and exp.count.with_ is not None:
            named.append(("count", exp.count.with_))
        for key, name in named:
            if name not in ruleset.ontology:
                raise ExpectationError(
                    ef.path,
                    exp.line_of(key),
                    key,
                    f"no affordance class `{name}` in the rules" + did_you_mean(name, known),
                )


def _num(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return str(v).lower()
    if isinstance(v, list):
        return "[" + ", ".join(_num(x) for x in v) + "]"
    return f"{v:.4g}"


def condition_text(c: dict[str, Any]) -> str:
    """``area >= support_min_area: measured 0.03 m^2, threshold 0.0375 m^2, margin -0.0075``."""
    unit = f" {c['unit']}" if c.get("unit") else ""
    if c.get("threshold") is None:
        shown = "" if c.get("measured") is None else f": {_num(c['measured'])}"
        return f"`{c['condition']}`{shown}"
    return (
        f"`{c['condition']}`: measured {_num(c['measured'])}{unit}, threshold "
        f"{_num(c['threshold'])}{unit}, margin {_num(c['margin'])}{unit}"
    )


def _why_not(facts: SceneFacts, p: Any, classes: set[str]) -> tuple[list[str], list[dict]]:
    """Lines and condition records: why no affordance of ``classes`` fired on ``p``."""
    lines, conds = [], []
    for e in facts.explain(p.id):
        if e.affordance not in classes:
            continue
        if not e.conditions:
            lines.append(f"{e.affordance}: {e.note or 'no clause'}")
            continue
        for c in e.failing or e.conditions:
            lines.append(f"{e.affordance} [{e.rule}] fails {condition_text(c)}")
            conds.append({"primitive": p.id, "affordance": e.affordance, "rule": e.rule, **c})
    return lines, conds


def _shown(prims: Sequence[Any]) -> list[Any]:
    return sorted(prims, key=lambda p: -int(p.n_points))[:MAX_SHOWN]


def _no_match(facts: SceneFacts, exp: Expectation, sel: Any) -> tuple[str, list[str]]:
    near = near_misses(sel, facts.primitives, up=facts.up, inliers=facts.inliers)
    details = [f"near miss: {describe(p)}: " + "; ".join(map(str, m)) for p, m in near]
    if not near:
        details = [f"no {sel.shape or 'primitive'} in the scene came close"]
    return f"selector {sel.text} matched no primitive", details


def _has(facts: SceneFacts, p: Any, classes: set[str], min_conf: float | None) -> list[Any]:
    hyps = [h for h in facts.by_primitive.get(int(p.id), []) if h.affordance in classes]
    return [h for h in hyps if min_conf is None or h.confidence >= min_conf]


def _check_select(facts: SceneFacts, exp: Expectation) -> dict[str, Any]:
    sel = exp.select
    assert sel is not None  # check_expectation's test
    matched = select(sel, facts.primitives, up=facts.up, inliers=facts.inliers)
    if not matched:
        message, details = _no_match(facts, exp, sel)
        return {"kind": "no-match", "message": message, "details": details}
    problems: list[tuple[str, str, list[str], list[Any], list[dict]]] = []
    tallies: list[tuple[str, str]] = []
    for name in exp.must:
        classes = facts.expand(name)
        ok = [p for p in matched if _has(facts, p, classes, exp.min_confidence)]
        good = bool(ok) if exp.match == "any" else len(ok) == len(matched)
        tallies.append((name, "tp" if good else "fn"))
        if good:
            continue
        lacking = [p for p in matched if p not in ok]
        low = [p for p in lacking if _has(facts, p, classes, None)]
        lines, conds = [], []
        for p in _shown(lacking):
            lines.append(f"matched {describe(p)}")
            if p in low:
                confs = ", ".join(
                    f"{h.affordance} {h.confidence:.2f}" for h in _has(facts, p, classes, None)
                )
                lines.append(f"  confidence {confs} < min_confidence {exp.min_confidence:g}")
            else:
                why, c = _why_not(facts, p, classes)
                lines += [f"  {w}" for w in why]
                conds += c
        kind = "low-confidence" if low and len(low) == len(lacking) else "missing"
        which = "any" if exp.match == "any" else "every"
        msg = f"must {name}: no hypothesis on {which} of {len(matched)} selected primitive(s)"
        if kind == "low-confidence":
            msg = f"must {name}: confidence below {exp.min_confidence:g}"
        problems.append((kind, msg, lines, lacking, conds))
    allowed = set().union(*(facts.expand(n) for n in exp.may)) if exp.may else set()
    for name in exp.must_not:
        classes = facts.expand(name) - allowed
        offenders = [(p, h) for p in matched for h in _has(facts, p, classes, None)]
        tallies.append((name, "fp" if offenders else "tn"))
        if not offenders:
            continue
        lines, conds = [], []
        for p, h in offenders[:MAX_SHOWN]:
            lines.append(f"matched {describe(p)}: {h.affordance} fired [{h.rule}]")
            nearest = sorted(
                (c for c in h.explanation if c.get("margin") is not None),
                key=lambda c: c["margin"],
            )[:2]
            lines += [f"  closest to failing: {condition_text(c)}" for c in nearest]
            conds += [{"primitive": p.id, "affordance": h.affordance, **c} for c in nearest]
        fired = sorted({h.affordance for _, h in offenders})
        msg = f"must_not {name}: {', '.join(fired)} fired on {len({p.id for p, _ in offenders})}"
        msg += " selected primitive(s)"
        problems.append(("forbidden", msg, lines, [p for p, _ in offenders], conds))
    out: dict[str, Any] = {"tallies": tallies, "primitives": [p.id for p in matched]}
    if problems:
        out["kind"] = problems[0][0]
        out["message"] = "; ".join(p[1] for p in problems)
        out["details"] = [line for p in problems for line in p[2]]
        out["conditions"] = [c for p in problems for c in p[4]]
    else:
        out["message"] = f"{len(matched)} selected: " + ", ".join(describe(p) for p in matched[:2])
    return out


def _check_count(facts: SceneFacts, exp: Expectation) -> dict[str, Any]:
    cnt = exp.count
    assert cnt is not None  # an expectation has `select` or `count` (the schema checks)
    matched = select(cnt.select, facts.primitives, up=facts.up, inliers=facts.inliers)
    if not matched and (cnt.at_least or 0) > 0:
        message, details = _no_match(facts, exp, cnt.select)
        return {"kind": "no-match", "message": message, "details": details}
    if cnt.with_ is None:
        having = matched
    else:
        having = [p for p in matched if _has(facts, p, facts.expand(cnt.with_), exp.min_confidence)]
    n = len(having)
    what = f"{n} of {len(matched)} selected" + (f" with {cnt.with_}" if cnt.with_ else "")
    out: dict[str, Any] = {"primitives": [p.id for p in having], "message": what}
    low, high = cnt.at_least, cnt.at_most
    if (low is not None and n < low) or (high is not None and n > high):
        bound = f"at least {low}" if low is not None and n < low else f"at most {high}"
        out["kind"] = "count"
        out["message"] = f"count: {what}, wanted {bound}"
        rest = [p for p in matched if p not in having]
        details = [f"counted {describe(p)}" for p in _shown(having)]
        if cnt.with_ is not None and n < (low or 0):
            for p in _shown(rest):
                why, _ = _why_not(facts, p, facts.expand(cnt.with_))
                details.append(f"not counted {describe(p)}")
                details += [f"  {w}" for w in why]
        out["details"] = details
    return out


def check_expectation(facts: SceneFacts, exp: Expectation, file: str) -> Result:
    """Check one expectation; never raises for a failing scene."""
    found = _check_select(facts, exp) if exp.select is not None else _check_count(facts, exp)
    failed = "kind" in found
    outcome = "failed" if failed else "passed"
    if exp.xfail is not None:
        outcome = "xfailed" if failed else "xpassed"
    message = found.get("message", "")
    if outcome == "xpassed":
        message = f"passed, but marked xfail ({exp.xfail}): remove the xfail"
    return Result(
        file=file,
        name=exp.name,
        line=exp.line,
        outcome=outcome,
        kind=found.get("kind"),
        message=message,
        details=tuple(found.get("details", ())),
        primitives=tuple(found.get("primitives", ())),
        conditions=tuple(found.get("conditions", ())),
        xfail=exp.xfail,
        tallies=tuple(found.get("tallies", ())),
    )


def check_file(
    ef: ExpectFile, facts_for: Callable[[], SceneFacts], file: str | None = None
) -> list[Result]:
    """Check every expectation of ``ef`` against the scene facts."""
    facts = facts_for()
    name = file or str(ef.path)
    return [check_expectation(facts, exp, name) for exp in ef.expectations]
