"""Evaluation: per-property columns built once per shape, compiled clauses run over them."""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from itertools import chain
from operator import attrgetter
from typing import Any

import numpy as np
from afford.geometry.primitives import Cylinder, Plane, Sphere

from ._check import CompiledAffordance, CompiledClause, Leaf, RuleSet
from ._diagnostics import EngineInputError
from ._props import PROPS, SHAPES
from ._units import display_unit, to_display

_TYPES = {Plane: "plane", Cylinder: "cylinder", Sphere: "sphere"}


def _unit_up(up: Sequence[float]) -> np.ndarray:
    u = np.asarray(up, dtype=float).reshape(-1)
    n = float(np.linalg.norm(u)) if u.shape == (3,) else 0.0
    if u.shape != (3,) or not math.isfinite(n) or n == 0.0:
        raise EngineInputError(f"up: expected a non-zero 3-vector, got {up!r}")
    return u / n


def _shape_of(p: Any) -> str:
    shape = _TYPES.get(type(p))
    if shape is None:
        raise EngineInputError(
            f"primitive {getattr(p, 'id', '?')}: expected Plane, Cylinder or Sphere, "
            f"got {type(p).__name__}"
        )
    return shape


def build_columns(
    shape: str,
    prims: Sequence[Any],
    *,
    up: np.ndarray,
    robot_position: Sequence[float] | None = None,
    extra: Mapping[str, np.ndarray] | None = None,
) -> dict[str, Any]:
    """One array per property for primitives of one shape (SI; vectors as (n, 3))."""
    n = len(prims)
    cols: dict[str, Any] = {"n": n, "up": up}
    f = lambda name: np.fromiter(map(attrgetter(name), prims), float, n)  # noqa: E731

    def v3(name: str) -> np.ndarray:
        flat = chain.from_iterable(map(attrgetter(name), prims))
        return np.fromiter(flat, float, 3 * n).reshape(n, 3)

    for name in ("height", "camera_distance", "rms", "n_points"):
        cols[name] = f(name)
    if shape == "plane":
        normal = v3("normal")
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        ext = np.fromiter(
            chain.from_iterable(map(attrgetter("extent"), prims)), float, 2 * n
        ).reshape(n, 2)
        axes = np.fromiter(
            chain.from_iterable(chain.from_iterable(map(attrgetter("axes"), prims))), float, 6 * n
        ).reshape(n, 2, 3)
        cols.update(normal=normal, area=f("area"), extent_major=ext[:, 0], extent_minor=ext[:, 1])
        centre = v3("centroid")
        h = np.cross(normal, up)
        hn = np.linalg.norm(h, axis=1)
        flat = hn < 1e-6
        h = np.where(flat[:, None], axes[:, 0], h / np.where(flat, 1.0, hn)[:, None])
        vert = np.cross(h, normal)
        along_h = np.abs(np.einsum("nkj,nj->nk", axes, h))
        along_v = np.abs(np.einsum("nkj,nj->nk", axes, vert))
        # `vert` is the in-plane direction of steepest ascent; it rises by sin(tilt) = |n × up|
        # per metre, so a face's vertical extent is its extent along `vert` times that
        cols["horizontal_extent"] = np.where(flat, ext[:, 0], np.sum(ext * along_h, axis=1))
        cols["vertical_extent"] = np.sum(ext * along_v, axis=1) * hn
    else:
        r = f("radius")
        cols.update(radius=r, diameter=2 * r)
        centre = v3("center")
        if shape == "cylinder":
            axis = v3("axis")
            axis /= np.linalg.norm(axis, axis=1, keepdims=True)
            length = f("length")
            c = np.abs(axis @ up)
            s = np.sqrt(np.clip(1 - c * c, 0, 1))
            cols.update(axis=axis, length=length)
            cols["vertical_extent"] = length * c + 2 * r * s
            cols["horizontal_extent"] = length * s + 2 * r
        else:
            cols["vertical_extent"] = 2 * r
            cols["horizontal_extent"] = 2 * r
    cols["top_height"] = cols["height"] + cols["vertical_extent"] / 2
    cols["bottom_height"] = cols["height"] - cols["vertical_extent"] / 2
    if shape == "plane":  # planes carry heights measured on their points, where geometry did
        for name in ("top_height", "bottom_height"):
            given = np.array([getattr(p, name, None) for p in prims], dtype=float)  # None: NaN
            cols[name] = np.where(np.isfinite(given), given, cols[name])
    if robot_position is None:
        cols["robot_distance"] = np.full(n, np.nan)
    else:
        rp = np.asarray(robot_position, float).reshape(3)
        cols["robot_distance"] = np.linalg.norm(centre - rp, axis=1)
    cols["free_standing"] = np.array([getattr(p, "free_standing", True) for p in prims], bool)
    for name, values in (extra or {}).items():
        cols[name] = values
    if "free_standing" in (extra or {}) and "attached" not in (extra or {}):
        cols["attached"] = ~np.asarray(cols["free_standing"], bool)
    elif "attached" in (extra or {}) and "free_standing" not in (extra or {}):
        cols["free_standing"] = ~np.asarray(cols["attached"], bool)
    else:
        cols.setdefault("attached", ~cols["free_standing"])
    return cols


def _extra_columns(extra, prims: Sequence[Any]) -> dict[str, np.ndarray]:
    """Validate ``extra`` (name -> sequence aligned with ``prims`` or mapping id -> value)."""
    out: dict[str, np.ndarray] = {}
    n = len(prims)
    for name, values in (extra or {}).items():
        prop = PROPS.get(name)
        if prop is None or prop.kind == "vec":
            raise EngineInputError(
                f"extra[{name!r}]: not a scalar property (known: "
                f"{', '.join(k for k, p in PROPS.items() if p.kind != 'vec')})"
            )
        dtype = bool if prop.kind == "bool" else float
        if isinstance(values, Mapping):
            default = prop.kind == "bool" and name == "free_standing"
            try:
                arr = np.array(
                    [values.get(p.id, default if dtype is bool else np.nan) for p in prims],
                    dtype=dtype,
                )
            except (TypeError, ValueError) as exc:
                raise EngineInputError(f"extra[{name!r}]: {exc}") from None
        else:
            try:
                arr = np.asarray(values, dtype=dtype).reshape(-1)
            except (TypeError, ValueError) as exc:
                raise EngineInputError(f"extra[{name!r}]: {exc}") from None
            if arr.shape != (n,):
                raise EngineInputError(f"extra[{name!r}]: {arr.shape[0]} values for {n} primitives")
        out[name] = arr
    return out


def _group(primitives: Sequence[Any]) -> dict[str, list[int]]:
    groups: dict[str, list[int]] = {s: [] for s in SHAPES}
    for i, p in enumerate(primitives):
        groups[_shape_of(p)].append(i)
    return groups


def _scalar(x: Any, i: int) -> Any:
    a = np.asarray(x)
    return a.item() if a.ndim == 0 else a[i].item()


def _leaf_result(leaf: Leaf, trace: dict, i: int) -> dict[str, Any]:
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
    conv = lambda v: _clean(to_display(v, leaf.dim))  # noqa: E731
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


def _clean(v: float) -> float | None:
    return None if not math.isfinite(v) else round(v, 6)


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
        plans = []
        for k, v in enumerate(self.clause.validations):
            plans.append(
                {
                    "strategy": v.strategy,
                    "action": v.action,
                    "along": v.along_text,
                    "direction": self._run.direction(k, self._i),
                    "measure": v.measure,
                    "op": v.op,
                    "threshold": _clean(to_display(v.threshold, v.dim)),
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
            self._expl = [_leaf_result(lf, tr, self._i) for lf in self.clause.leaves]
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
    up_v = _unit_up(up)
    prims = list(primitives)
    groups = _group(prims)
    ex = _extra_columns(extra, prims)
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
    shape = _shape_of(target)
    ex = _extra_columns(extra, prims)
    sub_extra = {k: v[pos[0] : pos[0] + 1] for k, v in ex.items()}
    cols = build_columns(
        shape, [target], up=_unit_up(up), robot_position=robot_position, extra=sub_extra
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
        conds = tuple(_leaf_result(lf, trace, 0) for lf in clause.leaves)
        out.append(Explanation(aff.name, aff.parent, shape, fired, clause.rule, conds))
    return out


__all__ = [
    "Explanation",
    "Hypothesis",
    "build_columns",
    "evaluate",
    "evaluate_masks",
    "explain",
]
