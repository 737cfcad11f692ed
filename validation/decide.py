"""Per-strategy decisions (Table I of Kaiser et al., Humanoids 2015) and :func:`validate`.

Force strategies compare the resistance r with ϑ. A force-limited controller settles just under
its set-point, so r counts as *reaching* ϑ from ``reach = (1 - saturation_tol) · ϑ``; the noise
margin m is the standard error of a window median times ``margin_sigmas``:

======================  ==========================  ===================  ==================
strategy                r ≥ reach                   r + m < reach        otherwise
======================  ==========================  ===================  ==================
1a, 2a (``r >= ϑ``)     validated (it resisted)     refuted (gave way)   inconclusive
1b, 2b (``r <= ϑ``)     refuted (did not give way)  validated            inconclusive
======================  ==========================  ===================  ==================

Before that: no contact, a contact inside the pre-contact window, a push shorter than
``min_push_s`` or noise σ above ``max_noise_fraction · ϑ`` are inconclusive; so is a robot whose
force limit (``force_limit_n``, when known) is below ``reach`` and that reached it (it could not
test ϑ), and a sensor that clipped below ``reach`` (the true peak is unknown). This assumes the
paper's protocol: the robot raises the force until the object gives way or its limit is
reached, then stops.

Strategy 3 compares the observed displacement with the rule's d: ``≥ d`` validated,
``≤ d - uncertainty`` refuted, inconclusive in between or when the primitive was not found in
the after scan.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any, Literal

import numpy.typing as npt
from afford.geometry.displacement import DisplacementMeasurement

from ._errors import ValidationInputError
from .evidence import Decision, DisplacementQuality, Evidence, ForceQuality, Plan, select_plan
from .frames import to_world
from .processing import ForceAnalysis, ForceParams, analyse_force
from .series import ForceSeries

__all__ = ["DisplacementMeasurement", "decide_displacement", "decide_force", "validate"]


def _quality(a: ForceAnalysis, saturation: str | None, limit: float | None) -> ForceQuality:
    return ForceQuality(
        n_samples=a.n_samples,
        rate_hz=a.rate_hz,
        duration_s=a.duration_s,
        n_nan=a.n_nan,
        noise_n=a.noise_n,
        bias_n=a.bias_n,
        contact_threshold_n=a.contact_threshold_n,
        onset_s=a.onset_s,
        contact_end_s=a.contact_end_s,
        push_duration_s=a.push_duration_s,
        peak_s=a.peak_s,
        margin_n=a.margin_n,
        n_spikes=a.n_spikes,
        creep_n_per_s=a.creep_n_per_s,
        creep=a.creep,
        saturated=saturation is not None,
        saturation=saturation,
        force_limit_n=limit,
    )


def decide_force(
    analysis: ForceAnalysis,
    plan: Plan,
    *,
    force_limit_n: float | None = None,
    params: ForceParams = ForceParams(),  # noqa: B008 (frozen)
) -> tuple[Decision, str, str | None]:
    """``(decision, reason, saturation)`` of one analysed series under one force plan."""
    if plan.measure != "resistance":
        raise ValidationInputError(f"strategy {plan.strategy} is not a force strategy")
    a, thr = analysis, plan.threshold
    if a.noise_n > params.max_noise_fraction * thr:
        return (
            "inconclusive",
            f"too noisy: σ {a.noise_n:.3g} N > {params.max_noise_fraction:g} × ϑ {thr:.4g} N",
            None,
        )
    if a.problem is not None:
        return "inconclusive", a.problem, None
    assert a.resistance_n is not None  # analyse_force sets it whenever there is no problem
    r = float(a.resistance_n)
    tol = params.saturation_tol
    reach = (1.0 - tol) * thr
    saturation = None
    if force_limit_n is not None and r >= (1.0 - tol) * force_limit_n:
        saturation = "limit"
    elif a.clipped_n is not None:
        saturation = "sensor"
    lim = f"the robot's force limit {force_limit_n:.4g} N" if force_limit_n else ""
    if saturation == "limit" and force_limit_n is not None and force_limit_n < reach:
        return "inconclusive", f"reached {lim} below ϑ {thr:.4g} N: ϑ untested", saturation
    if saturation == "sensor" and r < reach:
        return (
            "inconclusive",
            f"the sensor clipped (reading {a.clipped_n:.4g} N) at {r:.4g} N, below ϑ {thr:.4g} N",
            saturation,
        )
    held = "held at " + lim if saturation == "limit" else f"resisted {r:.4g} N"
    if r >= reach:
        if plan.at_least:
            return "validated", f"{held} ≥ ϑ {thr:.4g} N", saturation
        return "refuted", f"did not give way: {held} ≥ ϑ {thr:.4g} N", saturation
    if r + a.margin_n < reach:
        if plan.at_least:
            return "refuted", f"gave way at {r:.4g} N < ϑ {thr:.4g} N", saturation
        return "validated", f"gave way at {r:.4g} N ≤ ϑ {thr:.4g} N", saturation
    return (
        "inconclusive",
        f"{r:.4g} N is within the noise margin {a.margin_n:.2g} N of ϑ {thr:.4g} N",
        saturation,
    )


def decide_displacement(
    measurement: DisplacementMeasurement,
    plan: Plan | Mapping[str, Any],
    *,
    uncertainty_m: float = 0.005,
    hypothesis: str | None = None,
    source: str | None = None,
    weight: float = 1.0,
) -> Evidence:
    """Strategy 3: the observed displacement against the rule's minimum ``d``."""
    plan = select_plan(plan, measure="displacement")
    m, d = measurement, plan.threshold
    decision: Decision
    if m.problem is not None:
        decision, reason = "inconclusive", m.problem
    elif m.displacement_m >= d:
        decision, reason = "validated", f"moved {m.displacement_m:.3g} m ≥ d {d:.3g} m"
    elif m.displacement_m <= d - uncertainty_m:
        decision, reason = "refuted", f"moved only {m.displacement_m:.3g} m < d {d:.3g} m"
    else:
        decision = "inconclusive"
        reason = f"moved {m.displacement_m:.3g} m, within {uncertainty_m:g} m of d {d:.3g} m"
    return Evidence(
        strategy="3",
        decision=decision,
        reason=reason,
        measure="displacement",
        op=plan.op,
        threshold=d,
        unit="m",
        value=float(m.displacement_m) if m.problem is None else None,
        direction=plan.direction,
        quality=DisplacementQuality(
            n_points=m.n_points,
            fitness=m.fitness,
            rmse_m=m.rmse_m,
            registration=m.registration,
            registration_fitness=m.registration_fitness,
            uncertainty_m=uncertainty_m,
            displacement_vector_m=m.vector_m,
        ),
        weight=weight,
        source=source,
        hypothesis=hypothesis,
    )


def validate(
    series: ForceSeries,
    plan: Plan | Mapping[str, Any],
    *,
    direction: npt.ArrayLike | None = None,
    frame: Literal["world", "sensor"] = "world",
    q_world_sensor_xyzw: npt.ArrayLike | None = None,
    sign: Literal["action", "reaction"] = "action",
    force_limit_n: float | None = None,
    params: ForceParams = ForceParams(),  # noqa: B008 (frozen)
    hypothesis: str | None = None,
    weight: float = 1.0,
) -> Evidence:
    """Decide one force trial: a series and the hypothesis' plan → :class:`Evidence`.

    Parameters
    ----------
    series : ForceSeries
        As read (:func:`read_series`, :meth:`ForceSeries.from_columns`).
    plan : Plan or mapping
        The hypothesis' ``validation`` block (its first force plan is used) or a :class:`Plan`.
    direction : (3,) array, optional
        Push/pull direction in the world frame; default the plan's (``along ...``), else the
        force magnitude is used.
    frame, q_world_sensor_xyzw, sign
        See :func:`to_world`.
    force_limit_n : float, optional
        The robot's force limit; a resistance at it is reported as saturated (see module text).

    Raises
    ------
    SeriesError
        The series is too short for the windows.
    ValidationInputError
        A bad plan, direction or frame.
    """
    plan = select_plan(plan, measure="resistance")
    if force_limit_n is not None and not force_limit_n > 0:
        raise ValidationInputError(f"force_limit_n must be > 0, got {force_limit_n}")
    world = to_world(series, frame=frame, q_world_sensor_xyzw=q_world_sensor_xyzw, sign=sign)
    d = direction if direction is not None else plan.direction
    analysis = analyse_force(world, d, params=params, sensor_force_n=series.force_n)
    decision, reason, saturation = decide_force(
        analysis, plan, force_limit_n=force_limit_n, params=params
    )
    return Evidence(
        strategy=plan.strategy,
        decision=decision,
        reason=reason,
        measure="resistance",
        op=plan.op,
        threshold=plan.threshold,
        unit="N",
        value=analysis.resistance_n,
        direction=analysis.direction,
        quality=_quality(analysis, saturation, force_limit_n),
        weight=weight,
        source=series.source,
        hypothesis=hypothesis,
    )
