"""Validation plans (from a hypothesis' ``validation`` block) and evidence records.

A hypothesis serialises its plan as ``{"strategy": "1b", "action": "push", "along": "-normal",
"direction": [...], "measure": "resistance", "op": "<=", "threshold": 80.0, "unit": "N", "rule":
..., "prior": 0.5, "validated_at": 0.9, "refuted_at": 0.1, "alternatives": [...]}``
(``afford.engine``, ``docs/rules.md``). :class:`Plan` is one of those plans; :class:`Evidence`
is the outcome of one trial, with its quality and a decision ``validated``, ``refuted`` or
``inconclusive`` and the reason.
"""

from __future__ import annotations

import dataclasses
import math
from collections.abc import Mapping
from dataclasses import dataclass
from typing import Any, Literal

from ._errors import ValidationInputError

__all__ = [
    "DECISIONS",
    "FORCE_STRATEGIES",
    "STRATEGIES",
    "DisplacementQuality",
    "Evidence",
    "ForceQuality",
    "Plan",
    "plans_of",
    "select_plan",
]

FORCE_STRATEGIES = ("1a", "1b", "2a", "2b")
STRATEGIES = (*FORCE_STRATEGIES, "3")
DECISIONS = ("validated", "refuted", "inconclusive")
Decision = Literal["validated", "refuted", "inconclusive"]
_LENGTH_UNITS = {"m": 1.0, "cm": 0.01, "mm": 0.001}


def _num(d: Mapping[str, Any], key: str, src: str, *, default: Any = ...) -> float:
    v = d.get(key, default)
    if v is ...:
        raise ValidationInputError(f"{src}: missing field {key!r}")
    if not isinstance(v, (int, float)) or isinstance(v, bool) or not math.isfinite(v):
        raise ValidationInputError(f"{src}: field {key!r}: expected a number, got {v!r}")
    return float(v)


def _vec(v: Any, src: str, key: str) -> tuple[float, float, float] | None:
    if v is None:
        return None
    if (
        not isinstance(v, (list, tuple))
        or len(v) != 3
        or not all(isinstance(x, (int, float)) and not isinstance(x, bool) for x in v)
        or not all(math.isfinite(x) for x in v)
        or math.hypot(*v) < 1e-9
    ):
        raise ValidationInputError(
            f"{src}: field {key!r}: expected 3 numbers, not all 0, got {v!r}"
        )
    n = math.hypot(*v)
    return (v[0] / n, v[1] / n, v[2] / n)


@dataclass(frozen=True, slots=True)
class Plan:
    """One validation plan of a hypothesis: strategy, measure, ϑ (SI) and confidence policy."""

    strategy: str
    measure: str
    op: str
    threshold: float
    """ϑ in SI units: newtons for ``resistance``, metres for ``displacement``."""
    unit: str
    action: str | None = None
    along: str | None = None
    direction: tuple[float, float, float] | None = None
    rule: str | None = None
    prior: float = 0.5
    validated_at: float = 0.9
    refuted_at: float = 0.1

    @classmethod
    def from_json(
        cls, d: Mapping[str, Any], *, source: str = "validation", policy: Mapping | None = None
    ) -> Plan:
        """Read one plan; ``policy`` supplies ``prior``/``validated_at``/``refuted_at`` for an
        alternative (which has none of its own)."""
        if not isinstance(d, Mapping):
            raise ValidationInputError(f"{source}: expected an object, got {type(d).__name__}")
        strategy = d.get("strategy")
        if strategy is None:
            raise ValidationInputError(f"{source}: the hypothesis has no validation strategy")
        if strategy not in STRATEGIES:
            raise ValidationInputError(
                f"{source}: field 'strategy': {strategy!r} is not one of {', '.join(STRATEGIES)}"
            )
        measure = "displacement" if strategy == "3" else "resistance"
        if d.get("measure", measure) != measure:
            raise ValidationInputError(
                f"{source}: strategy {strategy} measures {measure}, not {d.get('measure')!r}"
            )
        op = d.get("op", "<=" if strategy in ("1b", "2b") else ">=")
        if op not in (">=", "<=", ">", "<"):
            raise ValidationInputError(f"{source}: field 'op': {op!r} is not a comparison")
        thr = _num(d, "threshold", source)
        unit = d.get("unit", "m" if measure == "displacement" else "N")
        if measure == "resistance" and unit != "N":
            raise ValidationInputError(f"{source}: field 'unit': resistance in {unit!r}, not N")
        if measure == "displacement":
            if unit not in _LENGTH_UNITS:
                raise ValidationInputError(f"{source}: field 'unit': {unit!r} is not a length")
            thr *= _LENGTH_UNITS[unit]
            unit = "m"
        pol = policy if policy is not None else d
        prior = _num(pol, "prior", source, default=0.5)
        v_at = _num(pol, "validated_at", source, default=0.9)
        r_at = _num(pol, "refuted_at", source, default=0.1)
        if not 0 <= r_at < prior < v_at <= 1:
            raise ValidationInputError(
                f"{source}: confidence policy needs 0 <= refuted_at < prior < validated_at <= 1, "
                f"got {r_at}, {prior}, {v_at}"
            )
        return cls(
            strategy=strategy,
            measure=measure,
            op=op,
            threshold=thr,
            unit=unit,
            action=d.get("action"),
            along=d.get("along"),
            direction=_vec(d.get("direction"), source, "direction"),
            rule=d.get("rule"),
            prior=prior,
            validated_at=v_at,
            refuted_at=r_at,
        )

    @property
    def at_least(self) -> bool:
        """True for ``resistance >= ϑ`` / ``displacement >= d`` (1a, 2a, 3)."""
        return self.op in (">=", ">")


def plans_of(validation: Mapping[str, Any], *, source: str = "validation") -> list[Plan]:
    """The hypothesis' plan and its alternatives (which share its confidence policy)."""
    if not isinstance(validation, Mapping):
        raise ValidationInputError(f"{source}: expected an object")
    plans = [Plan.from_json(validation, source=source)]
    for k, alt in enumerate(validation.get("alternatives") or ()):
        plans.append(Plan.from_json(alt, source=f"{source}.alternatives[{k}]", policy=validation))
    return plans


def select_plan(
    validation: Mapping[str, Any] | Plan,
    *,
    measure: Literal["resistance", "displacement"],
    source: str = "validation",
) -> Plan:
    """The first plan (main, then alternatives) that measures ``measure``."""
    if isinstance(validation, Plan):
        plans = [validation]
    else:
        plans = plans_of(validation, source=source)
    for plan in plans:
        if plan.measure == measure:
            return plan
    have = ", ".join(p.strategy for p in plans)
    raise ValidationInputError(f"{source}: no plan measures {measure} (strategies: {have})")


def _fields_json(obj: Any) -> dict[str, Any]:
    out = {}
    for f in dataclasses.fields(obj):
        v = getattr(obj, f.name)
        out[f.name] = list(v) if isinstance(v, tuple) else v
    return out


def _from_fields(cls: type, d: Any, src: str) -> Any:
    if not isinstance(d, Mapping):
        raise ValidationInputError(f"{src}: expected an object")
    names = {f.name for f in dataclasses.fields(cls)}
    unknown = sorted(set(d) - names)
    if unknown:
        raise ValidationInputError(f"{src}: unknown field {unknown[0]!r}")
    kw = {k: tuple(v) if isinstance(v, list) else v for k, v in d.items()}
    try:
        return cls(**kw)
    except TypeError as exc:
        raise ValidationInputError(f"{src}: {exc}") from None


@dataclass(frozen=True, slots=True)
class ForceQuality:
    """How good a force trial was: sampling, noise, contact timing, saturation, creep."""

    n_samples: int | None = None
    rate_hz: float | None = None
    duration_s: float | None = None
    n_nan: int = 0
    noise_n: float | None = None
    bias_n: tuple[float, float, float] | None = None
    contact_threshold_n: float | None = None
    onset_s: float | None = None
    contact_end_s: float | None = None
    push_duration_s: float | None = None
    peak_s: float | None = None
    margin_n: float | None = None
    n_spikes: int = 0
    creep_n_per_s: float | None = None
    creep: str | None = None
    saturated: bool = False
    saturation: str | None = None
    """``"limit"`` (held at the robot's force limit) or ``"sensor"`` (the sensor clipped)."""
    force_limit_n: float | None = None

    def to_json(self) -> dict[str, Any]:
        return _fields_json(self)

    @classmethod
    def from_json(cls, d: Any, *, source: str = "quality") -> ForceQuality:
        return _from_fields(cls, d, source)


@dataclass(frozen=True, slots=True)
class DisplacementQuality:
    """How good a displacement measurement was (strategy 3)."""

    n_points: int | None = None
    """Primitive points found in the before scan."""
    fitness: float | None = None
    """Fraction of them matched in the after scan (within the ICP distance)."""
    rmse_m: float | None = None
    registration: str | None = None
    """``"given"`` (scans in one frame) or ``"global"`` (after scan registered on the before)."""
    registration_fitness: float | None = None
    uncertainty_m: float | None = None
    displacement_vector_m: tuple[float, float, float] | None = None

    def to_json(self) -> dict[str, Any]:
        return _fields_json(self)

    @classmethod
    def from_json(cls, d: Any, *, source: str = "quality") -> DisplacementQuality:
        return _from_fields(cls, d, source)


@dataclass(frozen=True, slots=True)
class Evidence:
    """The outcome of one validation trial.

    ``value`` is the measured resistance (N) or displacement (m), None when none was measured;
    ``weight`` in (0, 1] scales its log-likelihood ratio (repeats at one contact are
    correlated: give them < 1).
    """

    strategy: str
    decision: Decision
    reason: str
    measure: str = "resistance"
    op: str = ">="
    threshold: float | None = None
    unit: str = "N"
    value: float | None = None
    direction: tuple[float, float, float] | None = None
    quality: ForceQuality | DisplacementQuality | None = None
    weight: float = 1.0
    source: str | None = None
    hypothesis: str | None = None

    def __post_init__(self) -> None:
        if self.strategy not in STRATEGIES:
            raise ValidationInputError(f"evidence: strategy {self.strategy!r} unknown")
        if self.decision not in DECISIONS:
            raise ValidationInputError(
                f"evidence: decision {self.decision!r} is not one of {', '.join(DECISIONS)}"
            )
        if not (isinstance(self.weight, (int, float)) and 0 < self.weight <= 1):
            raise ValidationInputError(f"evidence: weight must be in (0, 1], got {self.weight!r}")

    def to_json(self) -> dict[str, Any]:
        d = _fields_json(self)
        d["quality"] = None if self.quality is None else self.quality.to_json()
        return d

    @classmethod
    def from_json(cls, d: Any, *, source: str = "evidence") -> Evidence:
        """Read a record (as :meth:`to_json` writes it, or computed by a robot: ``strategy``,
        ``decision`` and ``reason`` are required, the rest optional)."""
        if not isinstance(d, Mapping):
            raise ValidationInputError(f"{source}: expected an object")
        for key in ("strategy", "decision", "reason"):
            if not isinstance(d.get(key), str):
                raise ValidationInputError(f"{source}: field {key!r}: expected a string")
        body = dict(d)
        q = body.pop("quality", None)
        measure = body.get("measure", "displacement" if d["strategy"] == "3" else "resistance")
        body["measure"] = measure
        body.setdefault("unit", "m" if measure == "displacement" else "N")
        if "direction" in body:
            body["direction"] = _vec(body["direction"], source, "direction")
        for key in ("threshold", "value"):
            if body.get(key) is not None:
                body[key] = _num(body, key, source)
        if q is not None:
            qcls = DisplacementQuality if measure == "displacement" else ForceQuality
            body["quality"] = qcls.from_json(q, source=f"{source}.quality")
        names = {f.name for f in dataclasses.fields(cls)}
        unknown = sorted(set(body) - names)
        if unknown:
            raise ValidationInputError(f"{source}: unknown field {unknown[0]!r}")
        try:
            return cls(**body)
        except TypeError as exc:
            raise ValidationInputError(f"{source}: {exc}") from None
        except ValidationInputError as exc:
            raise ValidationInputError(f"{source}: {str(exc).removeprefix('evidence: ')}") from None
