"""Synthetic force series with known answers for the validation tests and the benchmark."""

from __future__ import annotations

import numpy as np
from afford.validation import ForceSeries


def push_series(
    *,
    peak_n: float,
    behaviour: str = "yield",
    direction=(1.0, 0.0, 0.0),
    duration_s: float = 10.0,
    rate_hz: float = 1000.0,
    onset_s: float = 2.0,
    ramp_n_per_s: float = 50.0,
    after_n: float | None = None,
    release_s: float | None = None,
    noise_n: float = 0.5,
    bias_n=(0.0, 0.0, 0.0),
    creep_n_per_s=(0.0, 0.0, 0.0),
    seed: int = 0,
) -> tuple[np.ndarray, np.ndarray]:
    """``(t_s, force_n)``: the hand presses along ``direction`` from ``onset_s``, the force
    ramps at ``ramp_n_per_s`` to ``peak_n``; ``"yield"``: then drops to ``after_n`` (default
    0.6 peak, sliding friction); ``"hold"``: stays at the peak (the object resisted or the
    robot is at its limit). From ``release_s`` the hand lets go (force 0). Sensor bias, white
    noise and a linear creep are added on every axis."""
    rng = np.random.default_rng(seed)
    n = round(duration_s * rate_hz)
    t = np.arange(n) / rate_hz
    mag = np.clip((t - onset_s) * ramp_n_per_s, 0.0, None)
    t_peak = onset_s + peak_n / ramp_n_per_s
    if behaviour == "yield":
        after = 0.6 * peak_n if after_n is None else after_n
        mag = np.where(t > t_peak, after, mag)
    elif behaviour == "hold":
        mag = np.minimum(mag, peak_n)
    else:
        raise ValueError(behaviour)
    if release_s is not None:
        mag = np.where(t >= release_s, 0.0, mag)
    d = np.asarray(direction, float)
    d = d / np.linalg.norm(d)
    f = mag[:, None] * d[None, :]
    f += np.asarray(bias_n, float) + t[:, None] * np.asarray(creep_n_per_s, float)
    f += rng.normal(0.0, noise_n, size=f.shape)
    return t, f


def series(**kw) -> ForceSeries:
    t, f = push_series(**kw)
    return ForceSeries.from_arrays(t, f, source="synthetic")


def plan(strategy: str, threshold: float, direction=(1.0, 0.0, 0.0)) -> dict:
    """A hypothesis' validation block as the engine writes it."""
    action = "push" if strategy in ("1a", "1b", "3") else "grasp and pull"
    return {
        "strategy": strategy,
        "action": action,
        "along": "-normal" if direction is not None else None,
        "direction": None if direction is None else list(direction),
        "measure": "displacement" if strategy == "3" else "resistance",
        "op": "<=" if strategy in ("1b", "2b") else ">=",
        "threshold": threshold,
        "unit": "m" if strategy == "3" else "N",
        "rule": "rules/table1.aff:1",
        "prior": 0.5,
        "validated_at": 0.9,
        "refuted_at": 0.1,
        "alternatives": [],
    }
