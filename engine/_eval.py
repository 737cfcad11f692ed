"""Evaluation: per-property columns built once per shape, compiled clauses run over them."""

from __future__ import annotations

from typing import Any

import numpy as np

from ._columns import build_columns, extra_columns, group_by_shape, unit_up
from ._explain import Explanation, clean_number, explain, leaf_result
from ._model import CompiledAffordance, CompiledClause, RuleSet
from ._units import display_unit, to_display


class _Run:
    """One clause evaluated over the primitives of one shape (shared by its hypotheses)."""

    __slots__ = ("aff", "clause", "cols", "directions", "trace")

    def __init__(
        self, aff: CompiledAffordance, clause: CompiledClause, cols: dict, trace: dict
    ) -> None:
        self.aff, self.clause, self.cols, self.trace = aff, clause, cols, trace
        self.directions: list[np.ndarray | None] | None = None

    def direction(self, k: int, i: int) -> list[float] | None:
        if self.directions is None:
            self.directions = [
                None if v.along is None else np.asarray(v.along(self.cols, None), float)
                for v in self.clause.validations
            ]
        d = self.directions[k]
        if d is None:
            return None
        d = d if d.ndim == 1 else d[i]
        return [round(float(x), 6) + 0.0 for x in d]


class Hypothesis:
    """One affordance hypothesis for one primitive; validation plan and explanation are
    computed on first use (evaluation itself only builds these small objects)."""

    __slots__ = ("_expl", "_i", "_run", "_val", "confidence", "id", "primitive")

    def __init__(self, run: _Run, primitive: int, i: int) -> None:
        self._run = run
        self.primitive = primitive
        self._i = i
        self.id = f"{run.aff.name.lower()}-{primitive}"
        self.confidence = run.aff.confidence.prior
        self._expl: list[dict[str, Any]] | None = None
        self._val: dict[str, Any] | None = None

    @property
    def affordance(self) -> str:
        return self._run.aff.name

    @property
    def class_(self) -> str:
        return self._run.aff.parent

    @property
    def clause(self) -> CompiledClause:
        return self._run.clause

    @property
    def rule(self) -> str:
        """``file:line`` of the clause that fired."""
        return self._run.clause.rule

    @property
    def validation(self) -> dict[str, Any]:
        """The validation plan: strategy, action, direction, threshold, confidence policy."""
        if self._val is None:
            self._val = self._validation()
        return self._val

    def _validation(self) -> dict[str, Any]:
        plans: list[dict[str, Any]] = []
        for k, v in enumerate(self.clause.validations):
            plans.append(
                {
                    "strategy": v.strategy,
                    "action": v.action,
                    "along": v.along_text,
                    "direction": self._run.direction(k, self._i),
                    "measure": v.measure,
                    "op": v.op,
                    "threshold": clean_number(to_display(v.threshold, v.dim)),
                    "unit": display_unit(v.dim),
                    "rule": v.rule,
                }
            )
        pol = self._run.aff.confidence
        if not plans:
            plans = [{"strategy": None}]
        first = dict(plans[0])
        first.update(
            prior=pol.prior,
            validated_at=pol.validated,
            refuted_at=pol.refuted,
            alternatives=plans[1:],
        )
        return first

    @property
    def explanation(self) -> list[dict[str, Any]]:
        """Each condition of the clause: measured value, threshold, margin, passed."""
        if self._expl is None:
            tr = self._run.trace
            self._expl = [leaf_result(lf, tr, self._i) for lf in self.clause.leaves]
        return self._expl

    def to_json(self) -> dict[str, Any]:
        """``{"id", "affordance", "class", "primitive", "confidence", "rule", "validation",
        "explanation"}``."""
        return {
            "id": self.id,
            "affordance": self.affordance,
            "class": self.class_,
            "primitive": self.primitive,
            "confidence": self.confidence,
            "rule": self.rule,
            "validation": self.validation,
            "explanation": self.explanation,
        }

    def __repr__(self) -> str:
        return f"Hypothesis({self.affordance} on primitive {self.primitive}, {self.rule})"


def _run_all(ruleset: RuleSet, primitives, up, robot_position, extra, *, trace: bool = True):
    up_v = unit_up(up)
    prims = list(primitives)
    groups = group_by_shape(prims)
    ex = extra_columns(extra, prims)
    for shape, idx in groups.items():
        if not idx:
            continue
        sub = [prims[i] for i in idx]
        sub_extra = {k: v[idx] for k, v in ex.items()}
        cols = build_columns(shape, sub, up=up_v, robot_position=robot_position, extra=sub_extra)
        ids = np.fromiter((p.id for p in sub), np.int64, len(sub))
        for aff in ruleset.affordances:
            clause = aff.clauses.get(shape)
            if clause is None:
                continue
            tr: dict | None = {} if trace else None
            with np.errstate(all="ignore"):
                mask = np.asarray(clause.fn(cols, tr), bool)
            mask = np.broadcast_to(mask, (len(sub),))
            yield aff, clause, shape, cols, tr, mask, ids


def evaluate_masks(
    ruleset: RuleSet, primitives, *, up=(0.0, 0.0, 1.0), robot_position=None, extra=None
) -> dict[str, dict[str, np.ndarray]]:
    """``{affordance: {shape: bool mask over the primitives of that shape}}``: the vector core
    of `evaluate` (no explanation traces, no Python objects per hypothesis)."""
    out: dict[str, dict[str, np.ndarray]] = {}
    for aff, _c, shape, _cols, _tr, mask, _ids in _run_all(
        ruleset, primitives, up, robot_position, extra, trace=False
    ):
        out.setdefault(aff.name, {})[shape] = mask
    return out


def evaluate(
    ruleset: RuleSet, primitives, *, up=(0.0, 0.0, 1.0), robot_position=None, extra=None
) -> list[Hypothesis]:
    """Affordance hypotheses for ``primitives`` (several per primitive allowed).

    Parameters
    ----------
    ruleset : RuleSet
        From `load_rules`.
    primitives : sequence of Plane, Cylinder, Sphere
        The scene's primitives (world frame, SI).
    up : 3-vector
        The scene's up direction (normalised here).
    robot_position : 3-vector, optional
        Robot base position in the world frame, m; without it ``robot_distance`` is NaN and
        conditions on it are false.
    extra : mapping, optional
        Extra per-primitive values by property name (``free_standing``, ``attached`` or any
        scalar property), each a sequence aligned with ``primitives`` or a mapping id -> value.

    Returns
    -------
    list of Hypothesis
        Sorted by primitive id, then by affordance order in the rule file.
    """
    order = {a.name: k for k, a in enumerate(ruleset.affordances)}
    runs, pids, affk, runk, local = [], [], [], [], []
    for aff, clause, _shape, cols, tr, mask, ids in _run_all(
        ruleset, primitives, up, robot_position, extra
    ):
        hit = np.flatnonzero(mask)
        if not len(hit):
            continue
        runs.append(_Run(aff, clause, cols, tr))
        pids.append(ids[hit])
        local.append(hit)
        affk.append(np.full(len(hit), order[aff.name]))
        runk.append(np.full(len(hit), len(runs) - 1))
    if not runs:
        return []
    pid, ak, rk, loc = (np.concatenate(x) for x in (pids, affk, runk, local))
    perm = np.lexsort((ak, pid))
    return [
        Hypothesis(runs[r], p, i)
        for r, p, i in zip(rk[perm].tolist(), pid[perm].tolist(), loc[perm].tolist(), strict=True)
    ]


__all__ = [
    "Explanation",
    "Hypothesis",
    "build_columns",
    "evaluate",
    "evaluate_masks",
    "explain",
]
