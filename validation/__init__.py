"""afford.validation: validating hypotheses by touch (Kaiser et al., Humanoids 2015, Sec. III).

The robot pushes, pulls or lifts a primitive and measures the force it applies (strategies 1a,
1b, 2a, 2b of Table I) or the displacement it caused (strategy 3); evidence updates each
hypothesis' confidence, and a validated hypothesis can be instantiated as an Object-Action
Complex (:mod:`afford.engine.oac`). See ``docs/validation.md``.

Public API (plain functions over arrays; everything returned is a frozen dataclass)
-------------------------------------------------------------------------------------
Series
    ``read_series(path) -> ForceSeries`` reads CSV ``t,fx,fy,fz[,tx,ty,tz]`` or JSON columns;
    ``ForceSeries.from_columns({"t": [...], "fx": [...], ...}, source=...)`` takes the columns
    of a request body; ``ForceSeries.from_arrays(t_s, force_n, torque_nm=None)``. Bad series
    raise :class:`SeriesError` (a :class:`ValidationInputError`, a ``ValueError``) whose message
    names the file or field and the line or index.
Deciding
    ``validate(series, plan, *, direction=None, frame="world", q_world_sensor_xyzw=None,
    sign="action", force_limit_n=None, params=ForceParams(), hypothesis=None, weight=1.0)
    -> Evidence``, where ``plan`` is a hypothesis' ``validation`` block (JSON as the engine
    writes it) or a :class:`Plan`. ``analyse_force(series, direction, *, params)`` exposes the
    processing (bias, onset, noise, creep, spikes, resistance) as a :class:`ForceAnalysis`.
    ``decide_displacement(DisplacementMeasurement, plan) -> Evidence`` for strategy 3 (the
    measurement comes from :func:`afford.geometry.displacement.primitive_displacement`).
    Evidence a robot computed itself: ``Evidence.from_json({"strategy": "1b", "decision":
    "validated", "reason": "...", ...})``.
Confidence
    ``Belief.from_plan(hypothesis_id, plan)``; ``update_confidence(belief, evidence) -> Belief``
    (log-odds Bayes filter, sensor model per strategy: :data:`SENSOR_MODELS`);
    ``belief.confidence``, ``belief.status`` (``validated|refuted|hypothesis``),
    ``belief.history``.
State file
    ``load_state(path) -> ValidationState``; ``save_state(state, path)`` (atomic);
    ``state.with_belief(belief)``. Schema ``afford.validation-state/1``.
"""

from ._errors import SeriesError, ValidationInputError
from .confidence import (
    SENSOR_MODELS,
    Belief,
    SensorModel,
    Update,
    log_likelihood_ratio,
    update_confidence,
)
from .decide import DisplacementMeasurement, decide_displacement, decide_force, validate
from .evidence import (
    DECISIONS,
    FORCE_STRATEGIES,
    STRATEGIES,
    DisplacementQuality,
    Evidence,
    ForceQuality,
    Plan,
    plans_of,
    select_plan,
)
from .frames import R_from_quat_xyzw, parse_vector, to_world
from .processing import ForceAnalysis, ForceParams, analyse_force
from .series import ForceSeries, read_series
from .state import (
    STATE_SCHEMA,
    ValidationState,
    load_state,
    read_json,
    save_state,
    write_json_atomic,
)

__all__ = [
    "DECISIONS",
    "FORCE_STRATEGIES",
    "SENSOR_MODELS",
    "STATE_SCHEMA",
    "STRATEGIES",
    "Belief",
    "DisplacementMeasurement",
    "DisplacementQuality",
    "Evidence",
    "ForceAnalysis",
    "ForceParams",
    "ForceQuality",
    "ForceSeries",
    "Plan",
    "R_from_quat_xyzw",
    "SensorModel",
    "SeriesError",
    "Update",
    "ValidationInputError",
    "ValidationState",
    "analyse_force",
    "decide_displacement",
    "decide_force",
    "load_state",
    "log_likelihood_ratio",
    "parse_vector",
    "plans_of",
    "read_json",
    "read_series",
    "save_state",
    "select_plan",
    "to_world",
    "update_confidence",
    "validate",
    "write_json_atomic",
]
