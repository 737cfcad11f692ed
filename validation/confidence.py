"""Confidence of a hypothesis: a binary Bayes filter in log-odds with a sensor model per strategy.

h is the hypothesis ("pushable along n with ``|F| ≤ ϑ``"), static while the object does not
move (Thrun, Burgard, Fox, *Probabilistic Robotics* 2005, §4.2). With the rule file's prior
c₀ (clipped to ``[0.02, 0.98]``), ``L₀ = logit(c₀)`` and trials i with outcome zᵢ and weight
wᵢ ∈ (0, 1]::

    Lₙ = L₀ + Σᵢ wᵢ · ln[ p(zᵢ | h) / p(zᵢ | ¬h) ],      c = 1 / (1 + e^(−Lₙ))

* Order-independent: the trials are independent given h, so the posterior is a sum of logs;
  the sum is taken with :func:`math.fsum` (exactly rounded), so any order gives the same bits.
* Clamp on read, not on store: ``Lₙ`` is kept unclamped (a clamped store would make the order
  matter); only the confidence read from it is limited to ``[CLAMP, 1 - CLAMP]``.
* Inconclusive trials do not update (ratio 1); they are kept in the history and counted.
* ``p(z | h)`` comes from outcome counts of trials with known truth, add-one (Laplace)
  smoothed over the three outcomes, so no ratio is 0 or ∞ and no hypothesis becomes permanent.

The default counts (:data:`SENSOR_MODELS`) are assumptions until simulated trials calibrate them:
force strategies 16/2/2 (validated/refuted/inconclusive) of 20 trials when h holds and 2/16/2
when it does not (ratio 17/3: ±1.73 a trial, two agreeing trials take c₀ = 0.5 past 0.9);
strategy 3 18/1/1 and 1/18/1 (ratio 9.5: ±2.25, one observed displacement validates). A moved
object is a new hypothesis (its plan changed), not more evidence on the old one.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass, field, replace
from typing import Any

from ._errors import ValidationInputError
from .evidence import Evidence, Plan

__all__ = [
    "CLAMP",
    "PRIOR_CLIP",
    "SENSOR_MODELS",
    "Belief",
    "SensorModel",
    "Update",
    "log_likelihood_ratio",
    "update_confidence",
]

PRIOR_CLIP = (0.02, 0.98)
CLAMP = 1e-6
"""Confidence read from the log-odds is limited to [CLAMP, 1 - CLAMP]."""
_OUTCOMES = ("validated", "refuted", "inconclusive")


def logit(p: float) -> float:
    return math.log(p / (1.0 - p))


def sigmoid(x: float) -> float:
    if x >= 0:
        return 1.0 / (1.0 + math.exp(-x))
    e = math.exp(x)
    return e / (1.0 + e)


@dataclass(frozen=True, slots=True)
class SensorModel:
    """Outcome counts of trials with known truth: ``(validated, refuted, inconclusive)`` when
    h holds and when it does not; probabilities are add-one smoothed."""

    name: str
    counts_h: tuple[int, int, int]
    counts_not_h: tuple[int, int, int]

    def p(self, outcome: str, *, h: bool) -> float:
        counts = self.counts_h if h else self.counts_not_h
        return (counts[_OUTCOMES.index(outcome)] + 1) / (sum(counts) + 3)

    def llr(self, outcome: str) -> float:
        """``ln p(z|h) / p(z|¬h)``; 0 for inconclusive whatever the counts."""
        if outcome == "inconclusive":
            return 0.0
        return math.log(self.p(outcome, h=True) / self.p(outcome, h=False))


_FORCE = SensorModel("force/assumed", (16, 2, 2), (2, 16, 2))
SENSOR_MODELS: Mapping[str, SensorModel] = {
    "1a": _FORCE,
    "1b": _FORCE,
    "2a": _FORCE,
    "2b": _FORCE,
    "3": SensorModel("displacement/assumed", (18, 1, 1), (1, 18, 1)),
}


def log_likelihood_ratio(
    evidence: Evidence, *, models: Mapping[str, SensorModel] = SENSOR_MODELS
) -> float:
    """``w · ln p(z|h)/p(z|¬h)`` of one evidence record under its strategy's sensor model."""
    try:
        model = models[evidence.strategy]
    except KeyError:
        raise ValidationInputError(f"no sensor model for strategy {evidence.strategy!r}") from None
    return evidence.weight * model.llr(evidence.decision)


@dataclass(frozen=True, slots=True)
class Update:
    """One evidence record and the log-likelihood ratio it added."""

    evidence: Evidence
    log_likelihood_ratio: float

    def to_json(self) -> dict[str, Any]:
        return {
            "evidence": self.evidence.to_json(),
            "log_likelihood_ratio": self.log_likelihood_ratio,
        }

    @classmethod
    def from_json(cls, d: Any, *, source: str) -> Update:
        if not isinstance(d, Mapping) or "evidence" not in d:
            raise ValidationInputError(f"{source}: expected {{'evidence', 'log_likelihood_ratio'}}")
        llr = d.get("log_likelihood_ratio")
        if not isinstance(llr, (int, float)) or isinstance(llr, bool) or not math.isfinite(llr):
            raise ValidationInputError(f"{source}: field 'log_likelihood_ratio': not a number")
        return cls(Evidence.from_json(d["evidence"], source=f"{source}.evidence"), float(llr))


@dataclass(frozen=True, slots=True)
class Belief:
    """A hypothesis' belief: prior, policy levels and the whole evidence history.

    ``status`` is ``"validated"`` when ``confidence ≥ validated_at``, ``"refuted"`` when
    ``≤ refuted_at``, else ``"hypothesis"``.
    """

    hypothesis: str
    prior: float = 0.5
    validated_at: float = 0.9
    refuted_at: float = 0.1
    affordance: str | None = None
    primitive: int | None = None
    history: tuple[Update, ...] = field(default=())

    @classmethod
    def from_plan(
        cls,
        hypothesis: str,
        plan: Plan,
        *,
        affordance: str | None = None,
        primitive: int | None = None,
    ) -> Belief:
        return cls(
            hypothesis, plan.prior, plan.validated_at, plan.refuted_at, affordance, primitive
        )

    @property
    def log_odds(self) -> float:
        c0 = min(max(self.prior, PRIOR_CLIP[0]), PRIOR_CLIP[1])
        return math.fsum([logit(c0), *(u.log_likelihood_ratio for u in self.history)])

    @property
    def confidence(self) -> float:
        return min(max(sigmoid(self.log_odds), CLAMP), 1.0 - CLAMP)

    @property
    def status(self) -> str:
        c = self.confidence
        if c >= self.validated_at:
            return "validated"
        if c <= self.refuted_at:
            return "refuted"
        return "hypothesis"

    def counts(self) -> dict[str, int]:
        out = dict.fromkeys(_OUTCOMES, 0)
        for u in self.history:
            out[u.evidence.decision] += 1
        return out

    def to_json(self) -> dict[str, Any]:
        return {
            "hypothesis": self.hypothesis,
            "affordance": self.affordance,
            "primitive": self.primitive,
            "prior": self.prior,
            "validated_at": self.validated_at,
            "refuted_at": self.refuted_at,
            "log_odds": self.log_odds,
            "confidence": self.confidence,
            "status": self.status,
            "counts": self.counts(),
            "history": [u.to_json() for u in self.history],
        }

    @classmethod
    def from_json(cls, d: Any, *, source: str = "belief") -> Belief:
        """Read a belief; ``log_odds``, ``confidence``, ``status`` and ``counts`` are derived
        from the history and ignored on read."""
        if not isinstance(d, Mapping) or not isinstance(d.get("hypothesis"), str):
            raise ValidationInputError(f"{source}: expected an object with 'hypothesis'")
        hist = d.get("history", [])
        if not isinstance(hist, list):
            raise ValidationInputError(f"{source}: field 'history': expected a list")
        nums = {}
        for key, default in (("prior", 0.5), ("validated_at", 0.9), ("refuted_at", 0.1)):
            v = d.get(key, default)
            if not isinstance(v, (int, float)) or isinstance(v, bool) or not 0 <= v <= 1:
                raise ValidationInputError(f"{source}: field {key!r}: expected a number in [0, 1]")
            nums[key] = float(v)
        if not nums["refuted_at"] < nums["prior"] < nums["validated_at"]:
            raise ValidationInputError(f"{source}: needs refuted_at < prior < validated_at")
        prim = d.get("primitive")
        if prim is not None and (not isinstance(prim, int) or isinstance(prim, bool)):
            raise ValidationInputError(f"{source}: field 'primitive': expected an integer")
        return cls(
            d["hypothesis"],
            **nums,
            affordance=d.get("affordance"),
            primitive=prim,
            history=tuple(
                Update.from_json(u, source=f"{source}.history[{i}]") for i, u in enumerate(hist)
            ),
        )


def update_confidence(
    belief: Belief, evidence: Evidence, *, models: Mapping[str, SensorModel] = SENSOR_MODELS
) -> Belief:
    """The belief after one more evidence record (a new object; the history grows by one)."""
    if evidence.hypothesis is not None and evidence.hypothesis != belief.hypothesis:
        raise ValidationInputError(
            f"evidence for {evidence.hypothesis!r} cannot update {belief.hypothesis!r}"
        )
    upd = Update(evidence, log_likelihood_ratio(evidence, models=models))
    return replace(belief, history=(*belief.history, upd))
