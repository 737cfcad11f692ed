"""Object-Action Complexes instantiated from validated hypotheses (paper Fig. 1).

Krüger et al., "Object-Action Complexes: Grounded abstractions of sensory-motor processes",
Robotics and Autonomous Systems 59(10), 2011, define an OAC as (E, T, M): an execution
specification E, a prediction T of the action's effect on the world, and a measure M of how
reliably executing E has produced T. Kaiser et al. (Humanoids 2015, Sec. III and Fig. 1)
instantiate OACs from affordances that touch has validated. Here:

* E (:class:`ExecutionSpec`): the action (push, lift, lean, support, hold, grasp), end
  effector(s), approach and force directions, the force limit (the rule's ϑ: a validated
  ``resistance <= ϑ`` says ϑ is enough, a validated ``resistance >= ϑ`` that ϑ is safe),
  and contact/grasp points and a base placement — ``None`` until the grasp-point and
  reachability stage (issue 11) supplies them through :meth:`OAC.with_grasp`.
* T (:class:`PredictedEffect`): push → the object moves ≥ d along the push (d from the rule's
  strategy-3 plan); lift → it rises ≥ h; grasp → it moves with the hand; support, lean, hold
  → the primitive stays put under the load.
* M (:class:`Reliability`): a Beta posterior over the success rate, ``alpha = κ c + successes``,
  ``beta = κ (1 - c) + failures`` with c the hypothesis' confidence at instantiation and κ the
  prior strength (Murphy 2012, §3.3); its mean is the reliability. Order-independent.

Departure: Krüger's M is a running success statistic without a prior; we seed it from the
validation confidence so that a fresh OAC is neither certain nor useless.

The engine stays below validation in the data flow: :func:`instantiate` takes the
hypothesis JSON and any belief-like object (``hypothesis``, ``status``, ``confidence``), such as
``afford.validation.Belief``.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, replace
from typing import Any, Protocol

from afford.errors import AffordError

__all__ = [
    "OAC",
    "SCHEMA",
    "BeliefLike",
    "ExecutionSpec",
    "OACInputError",
    "OACRefused",
    "PredictedEffect",
    "Reliability",
    "instantiate",
]

SCHEMA = "afford.oac/1"

# affordance -> (action, end effectors); Table I's affordances and the ontology's body parts
_ACTIONS: dict[str, tuple[str, tuple[str, ...]]] = {
    "Support": ("support", ("foot",)),
    "Lean": ("lean", ("hand",)),
    "Hold": ("hold", ("hand",)),
    "Grasp": ("grasp", ("hand",)),
    "Push": ("push", ("hand",)),
    "Lift": ("lift", ("left_hand", "right_hand")),
}
_APPROACH_ALONG_FORCE = {"push", "lean", "support"}


class OACInputError(AffordError):
    """A malformed hypothesis or OAC document (names the file or field)."""


class OACRefused(Exception):
    """The hypothesis is not validated: no OAC. ``reason`` says why (status, confidence)."""

    def __init__(self, reason: str, *, status: str) -> None:
        super().__init__(reason)
        self.reason = reason
        self.status = status


class BeliefLike(Protocol):
    """What :func:`instantiate` needs of a belief (``afford.validation.Belief`` has it)."""

    @property
    def hypothesis(self) -> str: ...
    @property
    def status(self) -> str: ...
    @property
    def confidence(self) -> float: ...


Vec3 = tuple[float, float, float]


def _vec(v: Any, where: str) -> Vec3 | None:
    if v is None:
        return None
    if not isinstance(v, (list, tuple)) or len(v) != 3:
        raise OACInputError(f"{where}: expected 3 numbers, got {v!r}")
    try:
        out = (float(v[0]), float(v[1]), float(v[2]))
    except (TypeError, ValueError):
        raise OACInputError(f"{where}: expected 3 numbers, got {v!r}") from None
    if not all(math.isfinite(x) for x in out):
        raise OACInputError(f"{where}: not finite: {v!r}")
    return out


def _points(vs: Any, where: str) -> tuple[Vec3, ...]:
    """The 3-vectors of ``vs``, its nulls left out."""
    pts = (_vec(p, where) for p in vs)
    return tuple(p for p in pts if p is not None)


def _as_json(x: Any) -> Any:
    if isinstance(x, tuple):
        return [_as_json(v) for v in x]
    if isinstance(x, Mapping):
        return {k: _as_json(v) for k, v in x.items()}
    return x


@dataclass(frozen=True, slots=True)
class ExecutionSpec:
    """E: how to execute the action (world frame, metres, newtons)."""

    action: str
    end_effectors: tuple[str, ...]
    strategy: str | None = None
    """The validation strategy that established the affordance (Table I)."""
    approach_direction: Vec3 | None = None
    force_direction: Vec3 | None = None
    force_limit_n: float | None = None
    contact_points: tuple[Vec3, ...] | None = None
    """Issue 11 (grasp points): where the end effectors touch; None until given."""
    grasp_points: tuple[Mapping[str, Any], ...] | None = None
    """Issue 11: grasp poses as that stage writes them; None until given."""
    base_placement: Mapping[str, Any] | None = None
    """Issue 11: base pose from an inverse reachability map; None until given."""

    def to_json(self) -> dict[str, Any]:
        return {
            "action": self.action,
            "end_effectors": list(self.end_effectors),
            "strategy": self.strategy,
            "approach_direction": _as_json(self.approach_direction),
            "force_direction": _as_json(self.force_direction),
            "force_limit_N": self.force_limit_n,
            "contact_points": _as_json(self.contact_points),
            "grasp_points": _as_json(self.grasp_points),
            "base_placement": _as_json(self.base_placement),
        }


@dataclass(frozen=True, slots=True)
class PredictedEffect:
    """T: the effect executing E should have."""

    effect: str
    """``"moves"``, ``"rises"``, ``"follows_hand"`` or ``"stays"``."""
    text: str
    direction: Vec3 | None = None
    min_displacement_m: float | None = None
    """moves / rises: at least this far (along ``direction``)."""
    max_displacement_m: float | None = None
    """stays: at most this far."""

    def to_json(self) -> dict[str, Any]:
        return {
            "effect": self.effect,
            "text": self.text,
            "direction": _as_json(self.direction),
            "min_displacement_m": self.min_displacement_m,
            "max_displacement_m": self.max_displacement_m,
        }


@dataclass(frozen=True, slots=True)
class Reliability:
    """M: Beta posterior over the success rate of executing E."""

    prior_confidence: float
    prior_strength: float = 2.0
    successes: int = 0
    failures: int = 0

    @property
    def alpha(self) -> float:
        return self.prior_strength * self.prior_confidence + self.successes

    @property
    def beta(self) -> float:
        return self.prior_strength * (1.0 - self.prior_confidence) + self.failures

    @property
    def mean(self) -> float:
        return self.alpha / (self.alpha + self.beta)

    def with_outcome(self, success: bool) -> Reliability:
        if success:
            return replace(self, successes=self.successes + 1)
        return replace(self, failures=self.failures + 1)

    def to_json(self) -> dict[str, Any]:
        return {
            "mean": self.mean,
            "alpha": self.alpha,
            "beta": self.beta,
            "successes": self.successes,
            "failures": self.failures,
            "prior_confidence": self.prior_confidence,
            "prior_strength": self.prior_strength,
        }


@dataclass(frozen=True, slots=True)
class OAC:
    """An Object-Action Complex (E, T, M) for one validated hypothesis."""

    id: str
    hypothesis: str
    affordance: str
    class_: str | None
    primitive: int | None
    rule: str | None
    confidence: float
    """The hypothesis' confidence when the OAC was instantiated."""
    execution: ExecutionSpec
    prediction: PredictedEffect
    reliability: Reliability

    def with_outcome(self, success: bool) -> OAC:
        """The OAC after one execution: its reliability counts the outcome."""
        return replace(self, reliability=self.reliability.with_outcome(success))

    def with_grasp(
        self,
        *,
        contact_points: Sequence[Sequence[float]] | None = None,
        grasp_points: Sequence[Mapping[str, Any]] | None = None,
        base_placement: Mapping[str, Any] | None = None,
    ) -> OAC:
        """Plug in what the grasp-point / reachability stage (issue 11) computes; fields left
        None keep their value."""
        e = self.execution
        if contact_points is not None:
            e = replace(e, contact_points=_points(contact_points, "contact_points"))
        if grasp_points is not None:
            e = replace(e, grasp_points=tuple(dict(g) for g in grasp_points))
        if base_placement is not None:
            e = replace(e, base_placement=dict(base_placement))
        return replace(self, execution=e)

    def to_json(self) -> dict[str, Any]:
        return {
            "schema": SCHEMA,
            "id": self.id,
            "hypothesis": self.hypothesis,
            "affordance": self.affordance,
            "class": self.class_,
            "primitive": self.primitive,
            "rule": self.rule,
            "confidence": self.confidence,
            "execution": self.execution.to_json(),
            "prediction": self.prediction.to_json(),
            "reliability": self.reliability.to_json(),
        }

    @classmethod
    def from_json(cls, d: Any, *, source: str = "oac") -> OAC:
        """Read an ``afford.oac/1`` document (derived reliability fields are recomputed)."""
        if not isinstance(d, Mapping) or d.get("schema") != SCHEMA:
            got = d.get("schema") if isinstance(d, Mapping) else type(d).__name__
            raise OACInputError(f"{source}: field 'schema': expected {SCHEMA!r}, got {got!r}")
        try:
            e, t, m = d["execution"], d["prediction"], d["reliability"]
            execution = ExecutionSpec(
                action=str(e["action"]),
                end_effectors=tuple(str(x) for x in e["end_effectors"]),
                strategy=e.get("strategy"),
                approach_direction=_vec(e.get("approach_direction"), f"{source}: execution"),
                force_direction=_vec(e.get("force_direction"), f"{source}: execution"),
                force_limit_n=e.get("force_limit_N"),
                contact_points=None
                if e.get("contact_points") is None
                else _points(e["contact_points"], f"{source}: contact_points"),
                grasp_points=None
                if e.get("grasp_points") is None
                else tuple(dict(g) for g in e["grasp_points"]),
                base_placement=e.get("base_placement"),
            )
            prediction = PredictedEffect(
                effect=str(t["effect"]),
                text=str(t["text"]),
                direction=_vec(t.get("direction"), f"{source}: prediction.direction"),
                min_displacement_m=t.get("min_displacement_m"),
                max_displacement_m=t.get("max_displacement_m"),
            )
            succ, fail = m["successes"], m["failures"]
            if not all(
                isinstance(x, int) and not isinstance(x, bool) and x >= 0 for x in (succ, fail)
            ):
                raise OACInputError(f"{source}: reliability counts must be whole numbers >= 0")
            c0, k = float(m["prior_confidence"]), float(m["prior_strength"])
            if not (0.0 <= c0 <= 1.0 and k > 0):
                raise OACInputError(f"{source}: reliability prior out of range")
            return cls(
                id=str(d["id"]),
                hypothesis=str(d["hypothesis"]),
                affordance=str(d["affordance"]),
                class_=d.get("class"),
                primitive=d.get("primitive"),
                rule=d.get("rule"),
                confidence=float(d["confidence"]),
                execution=execution,
                prediction=prediction,
                reliability=Reliability(c0, k, succ, fail),
            )
        except KeyError as exc:
            raise OACInputError(f"{source}: missing field {exc.args[0]!r}") from None
        except (TypeError, ValueError) as exc:
            if isinstance(exc, OACInputError):
                raise
            raise OACInputError(f"{source}: {exc}") from None


def _plans(validation: Mapping[str, Any]) -> list[Mapping[str, Any]]:
    return [validation, *(validation.get("alternatives") or ())]


def _refusal(hyp_id: str, belief: BeliefLike) -> str:
    c = belief.confidence
    counts = getattr(belief, "counts", None)
    trials = ""
    if callable(counts):
        n = counts()
        total = sum(n.values())
        if total == 0:
            return (
                f"hypothesis {hyp_id} has no evidence yet (confidence {c:.3g}): validate it first"
            )
        trials = (
            f" after {total} trial(s): {n['validated']} validated, {n['refuted']} refuted, "
            f"{n['inconclusive']} inconclusive"
        )
    if belief.status == "refuted":
        at = getattr(belief, "refuted_at", None)
        lvl = f" ≤ {at:g}" if at is not None else ""
        return f"hypothesis {hyp_id} is refuted: confidence {c:.3g}{lvl}{trials}"
    at = getattr(belief, "validated_at", None)
    lvl = f" < {at:g}" if at is not None else ""
    return f"hypothesis {hyp_id} is not validated: confidence {c:.3g}{lvl}{trials}"


def instantiate(
    hypothesis: Mapping[str, Any],
    belief: BeliefLike,
    *,
    direction: Sequence[float] | None = None,
    end_effectors: Sequence[str] | None = None,
    lift_height_m: float = 0.05,
    stay_tolerance_m: float = 0.01,
    prior_strength: float = 2.0,
) -> OAC:
    """The OAC of a validated hypothesis (``afford.extract/1`` hypothesis JSON).

    Parameters
    ----------
    hypothesis : mapping
        ``{"id", "affordance", "class", "primitive", "rule", "validation": {...}}``.
    belief : BeliefLike
        Its belief; ``status`` must be ``"validated"``.
    direction : (3,) floats, optional
        Force direction when the plan has none (e.g. the one the trial used).
    end_effectors : sequence of str, optional
        Overrides the affordance's default (``Lift``: both hands; ``Support``: a foot; ...).

    Raises
    ------
    OACRefused
        The hypothesis is not validated (or refuted); ``reason`` says so with its confidence.
    OACInputError
        The hypothesis JSON lacks a field, or the belief is another hypothesis'.
    """
    if not isinstance(hypothesis, Mapping):
        raise OACInputError("hypothesis: expected an object")
    try:
        hyp_id, aff = str(hypothesis["id"]), str(hypothesis["affordance"])
        validation = hypothesis["validation"]
    except KeyError as exc:
        raise OACInputError(f"hypothesis: missing field {exc.args[0]!r}") from None
    if belief.hypothesis != hyp_id:
        raise OACInputError(f"belief is for {belief.hypothesis!r}, not {hyp_id!r}")
    if belief.status != "validated":
        raise OACRefused(_refusal(hyp_id, belief), status=belief.status)
    plans = _plans(validation)
    force = next((p for p in plans if p.get("measure") == "resistance"), None)
    moved = next((p for p in plans if p.get("strategy") == "3"), None)
    fallback = str(validation.get("action") or "push").split()[-1]
    action, effectors = _ACTIONS.get(aff, (fallback, ("hand",)))
    if end_effectors is not None:
        effectors = tuple(end_effectors)
    d = _vec(validation.get("direction"), "validation.direction")
    if d is None:
        d = _vec(direction, "direction")
    limit = float(force["threshold"]) if force and force.get("threshold") is not None else None
    execution = ExecutionSpec(
        action=action,
        end_effectors=tuple(effectors),
        strategy=validation.get("strategy"),
        approach_direction=d if action in _APPROACH_ALONG_FORCE else None,
        force_direction=d,
        force_limit_n=limit,
    )
    if action == "push":
        dmin = float(moved["threshold"]) if moved and moved.get("unit") == "m" else None
        text = "the object moves" + (f" ≥ {dmin:g} m" if dmin is not None else "")
        prediction = PredictedEffect("moves", text + " along the push", d, dmin)
    elif action == "lift":
        prediction = PredictedEffect(
            "rises", f"the object rises ≥ {lift_height_m:g} m when lifted", d, lift_height_m
        )
    elif action == "grasp":
        prediction = PredictedEffect("follows_hand", "the object moves with the closed hand", d)
    else:
        text = f"the primitive stays within {stay_tolerance_m:g} m under the load"
        if limit is not None:
            text += f" (≤ {limit:g} N)"
        prediction = PredictedEffect("stays", text, d, None, stay_tolerance_m)
    return OAC(
        id=f"oac-{hyp_id}",
        hypothesis=hyp_id,
        affordance=aff,
        class_=hypothesis.get("class"),
        primitive=hypothesis.get("primitive"),
        rule=hypothesis.get("rule"),
        confidence=float(belief.confidence),
        execution=execution,
        prediction=prediction,
        reliability=Reliability(float(belief.confidence), prior_strength),
    )
