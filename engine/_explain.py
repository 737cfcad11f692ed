"""Explanations: what each condition of a clause measured, against what, with what margin.

`leaf_result` turns one traced `Leaf` into the JSON an explanation shows (shared by
`Hypothesis.explanation` and `explain`); `explain` evaluates every affordance on one primitive.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import numpy as np

from ._columns import build_columns, extra_columns, shape_of, unit_up
from ._diagnostics import EngineInputError
from ._model import Leaf, RuleSet
from ._units import display_unit, to_display


def _scalar(x: Any, i: int) -> Any:
    a = np.asarray(x)
    return a.item() if a.ndim == 0 else a[i].item()


def leaf_result(leaf: Leaf, trace: dict, i: int) -> dict[str, Any]:
    if leaf.index not in trace:
        return {
            "condition": leaf.text,
            "line": leaf.line,
            "passed": None,
            "measured": None,
            "threshold": None,
            "unit": display_unit(leaf.dim),
            "margin": None,
        }
    entry = trace[leaf.index]
    measured, threshold, ok = entry[0], entry[1], entry[2]
    passed = bool(_scalar(ok, i))
    text = ("not " if leaf.negated else "") + leaf.text
    if leaf.negated:
        passed = not passed
    if leaf.kind == "bool":
        return {
            "condition": text,
            "line": leaf.line,
            "passed": passed,
            "measured": bool(_scalar(measured, i)),
            "threshold": None,
            "unit": "",
            "margin": None,
        }
    x = float(_scalar(measured, i))
    if leaf.kind == "range":
        lo, hi = float(_scalar(threshold[0], i)), float(_scalar(threshold[1], i))
        margin = min(x - lo, hi - x)
    else:
        t = float(_scalar(threshold, i))
        if leaf.kind == "direction":
            margin = t - x  # x is the deviation from the relation
        else:
            margin = x - t if leaf.op in (">=", ">") else t - x
    if leaf.negated:
        margin = -margin
    conv = lambda v: clean_number(to_display(v, leaf.dim))  # noqa: E731
    thr: Any = [conv(lo), conv(hi)] if leaf.kind == "range" else conv(t)
    out = {
        "condition": text,
        "line": leaf.line,
        "passed": passed,
        "measured": conv(x),
        "threshold": thr,
        "unit": display_unit(leaf.dim),
        "margin": conv(margin),
    }
    if leaf.kind == "direction":
        out.update(relation=leaf.op, angle=conv(float(_scalar(entry[3], i))))
    return out


def clean_number(v: float) -> float | None:
    return None if not math.isfinite(v) else round(v, 6)


@dataclass(frozen=True)
class Explanation:
    """Why one affordance did or did not fire on one primitive."""

    affordance: str
    class_: str
    shape: str
    fired: bool
    rule: str | None
    conditions: tuple[dict[str, Any], ...]
    note: str = ""

    @property
    def failing(self) -> tuple[dict[str, Any], ...]:
        """The conditions that failed (with their negative margins)."""
        return tuple(c for c in self.conditions if c["passed"] is False)

    def to_json(self) -> dict[str, Any]:
        return {
            "affordance": self.affordance,
            "class": self.class_,
            "shape": self.shape,
            "fired": self.fired,
            "rule": self.rule,
            "conditions": list(self.conditions),
            "failing": list(self.failing),
            "note": self.note,
        }

    def to_text(self) -> str:
        """Human-readable lines for ``afford rules explain``."""
        head = f"{self.affordance} ({self.class_}): {'FIRED' if self.fired else 'not fired'}"
        if self.rule:
            head += f"  [{self.rule}]"
        lines = [head]
        if self.note:
            lines.append(f"  {self.note}")
        for c in self.conditions:
            mark = "ok  " if c["passed"] else "FAIL"
            unit = f" {c['unit']}" if c["unit"] else ""
            if c["threshold"] is None:
                shown = "" if c["measured"] is None else f": {_num(c['measured'])}"
                lines.append(f"  {mark} {c['condition']}{shown}")
                continue
            thr = c["threshold"]
            thr_s = f"[{_num(thr[0])}, {_num(thr[1])}]" if isinstance(thr, list) else _num(thr)
            lines.append(
                f"  {mark} {c['condition']}: measured {_num(c['measured'])}{unit}, "
                f"threshold {thr_s}{unit}, margin {_num(c['margin'])}{unit}"
            )
        for c in self.failing if not self.fired else ():
            if c["margin"] is not None:
                unit = f" {c['unit']}" if c["unit"] else ""
                lines.append(f"  -> fails `{c['condition']}` by {_num(-c['margin'])}{unit}")
            else:
                lines.append(f"  -> fails `{c['condition']}`")
        return "\n".join(lines)


def _num(v: Any) -> str:
    if v is None:
        return "n/a"
    if isinstance(v, bool):
        return str(v).lower()
    return f"{v:.4g}"


def explain(
    ruleset: RuleSet,
    primitives,
    primitive_id: int,
    *,
    up=(0.0, 0.0, 1.0),
    robot_position=None,
    extra=None,
) -> list[Explanation]:
    """For primitive ``primitive_id``, one `Explanation` per affordance of the rule set."""
    prims = list(primitives)
    pos = [k for k, p in enumerate(prims) if getattr(p, "id", None) == primitive_id]
    if not pos:
        known = ", ".join(str(p.id) for p in prims[:20])
        raise EngineInputError(
            f"no primitive with id {primitive_id} (ids: {known}"
            f"{', ...' if len(prims) > 20 else ''})"
        )
    target = prims[pos[0]]
    shape = shape_of(target)
    ex = extra_columns(extra, prims)
    sub_extra = {k: v[pos[0] : pos[0] + 1] for k, v in ex.items()}
    cols = build_columns(
        shape, [target], up=unit_up(up), robot_position=robot_position, extra=sub_extra
    )
    out = []
    for aff in ruleset.affordances:
        clause = aff.clauses.get(shape)
        if clause is None:
            have = ", ".join(aff.clauses) or "none"
            out.append(
                Explanation(
                    aff.name,
                    aff.parent,
                    shape,
                    False,
                    None,
                    (),
                    f"no {shape} clause (clauses: {have})",
                )
            )
            continue
        trace: dict = {}
        with np.errstate(all="ignore"):
            fired = bool(np.broadcast_to(np.asarray(clause.fn(cols, trace), bool), (1,))[0])
        conds = tuple(leaf_result(lf, trace, 0) for lf in clause.leaves)
        out.append(Explanation(aff.name, aff.parent, shape, fired, clause.rule, conds))
    return out
