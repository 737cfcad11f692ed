"""Force series → resistance: bias, contact onset, push window, noise, creep, spikes, clipping.

Kaiser et al. (Humanoids 2015, Sec. III-B) push or pull until the object gives way or the
robot's force limit is reached and compare the largest force with ϑ. A real wrist sensor adds
an offset, noise, slow creep (thermal drift), spikes and clipping, so we measure:

* **bias**: per axis, the median of the pre-contact period (everything before the onset); when
  that period lasts ``creep_min_s`` or more, a line through the medians of its two halves
  (slow creep, extrapolated); when the series also has ``bias_window_s`` of samples after the
  contact ended, a line from the pre-contact to the post-contact median instead (interpolated,
  better than extrapolated). Detection and bias are iterated until the onset stops moving.
* **noise** σ: the median absolute deviation of first differences over the pre-contact period
  (robust to creep and spikes), ``σ = 1.4826 · MAD(Δs) / √2``.
* **onset**: the force along the push first exceeds the pre-contact level by
  ``max(onset_sigmas·σ, min_contact_n)`` for ``onset_hold_s``; the onset is the last sample
  before that within σ of the pre-contact level. The push window ends where the threshold
  last holds.
* **resistance**: the largest median over ``window_s`` windows inside the push window
  (half-overlapping, then every offset around the best): a force the robot sustained, not a
  spike (MuJoCo's contact forces flicker; robot-and-sim.md §2 recommends window medians).
  Its noise margin is ``margin_sigmas · 1.2533 σ / √w`` (standard error of a median of w samples).

Departure from the paper: the paper reads the peak force directly; we use window medians, and
report the quality figures the paper leaves out.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace

import numpy as np
import numpy.typing as npt
from numpy.lib.stride_tricks import sliding_window_view

from ._errors import SeriesError, ValidationInputError
from .series import ForceSeries

__all__ = ["ForceAnalysis", "ForceParams", "analyse_force"]

_MIN_PRE_SAMPLES = 10
_MIN_WINDOW_SAMPLES = 5


@dataclass(frozen=True, slots=True)
class ForceParams:
    """Tuning of force processing and decisions (seconds, newtons, fractions)."""

    bias_window_s: float = 0.2
    """Pre-contact window the series must start with (bias and noise come from it)."""
    min_push_s: float = 0.1
    """Shortest push window that can be decided."""
    window_s: float = 0.02
    """Median window of the resistance: a force held for ≥ 2 windows counts, spikes do not."""
    onset_sigmas: float = 6.0
    min_contact_n: float = 1.0
    onset_hold_s: float = 0.02
    saturation_tol: float = 0.03
    """A force within this fraction below ϑ (or the force limit) counts as reaching it: a
    force-limited controller settles just under its set-point."""
    margin_sigmas: float = 3.0
    max_noise_fraction: float = 0.1
    """Noise σ above this fraction of ϑ: too noisy to decide."""
    spike_sigmas: float = 8.0
    creep_min_s: float = 0.5
    """Shortest pre-contact period over which a creep slope is fitted."""

    def __post_init__(self) -> None:
        for name in (
            "bias_window_s",
            "min_push_s",
            "window_s",
            "onset_sigmas",
            "onset_hold_s",
            "margin_sigmas",
            "max_noise_fraction",
            "spike_sigmas",
            "creep_min_s",
        ):
            v = getattr(self, name)
            if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
                raise ValidationInputError(f"ForceParams.{name} must be > 0, got {v!r}")
        if not 0 <= self.saturation_tol < 1 or not self.min_contact_n >= 0:
            raise ValidationInputError("ForceParams: saturation_tol in [0, 1), min_contact_n >= 0")


@dataclass(frozen=True, slots=True)
class ForceAnalysis:
    """What one force series says, before comparing with ϑ. Times in the series' clock."""

    n_samples: int
    rate_hz: float
    duration_s: float
    n_nan: int
    direction: tuple[float, float, float] | None
    """Unit push direction; None: the force magnitude was used."""
    bias_n: tuple[float, float, float]
    noise_n: float
    contact_threshold_n: float
    creep_n_per_s: float
    creep: str
    """``"none"``, ``"pre-contact"`` (extrapolated) or ``"pre-post"`` (interpolated)."""
    onset_s: float | None = None
    contact_end_s: float | None = None
    push_duration_s: float | None = None
    resistance_n: float | None = None
    peak_s: float | None = None
    margin_n: float = 0.0
    n_spikes: int = 0
    clipped_n: float | None = None
    """Reading at which an axis clipped (≥ 5 samples at exactly its peak), else None."""
    problem: str | None = None
    """Why the series cannot be decided (no contact, too short, ...), else None."""


def _xyz(v: np.ndarray) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def _unit(d: npt.ArrayLike) -> np.ndarray:
    v = np.asarray(d, dtype=np.float64).reshape(-1)
    n = float(np.linalg.norm(v)) if v.shape == (3,) else 0.0
    if v.shape != (3,) or not math.isfinite(n) or n < 1e-9:
        raise ValidationInputError(f"direction: expected a non-zero X,Y,Z, got {v.tolist()}")
    return v / n


def _noise(s: np.ndarray) -> float:
    d = np.diff(s)
    if d.size < 2:
        return 0.0
    return float(1.4826 * np.median(np.abs(d - np.median(d))) / math.sqrt(2.0))


def _runs(above: np.ndarray, h: int) -> tuple[int | None, int | None]:
    """First start and last end of a run of ≥ h True samples."""
    c = np.concatenate(([0], np.cumsum(above, dtype=np.int64)))
    full = np.flatnonzero(c[h:] - c[:-h] == h)
    if full.size == 0:
        return None, None
    return int(full[0]), int(full[-1]) + h - 1


def _mid(t_sorted: np.ndarray) -> float:
    """Median of sorted times."""
    n = t_sorted.shape[0]
    return float(0.5 * (t_sorted[(n - 1) // 2] + t_sorted[n // 2]))


def _bias_model(t, Fc, i_pre_end, i_post_start, p: ForceParams):
    """(b0 (3,), slope (3,), tb, kind) from the pre-contact period and a post-contact one.

    ``Fc`` is the (3, N) force, one contiguous row per axis (medians along rows are fast)."""
    n = t.shape[0]
    pre_t, pre_F = t[:i_pre_end], Fc[:, :i_pre_end]
    b_pre = np.median(pre_F, axis=1)
    t_pre = _mid(pre_t)
    if i_post_start is not None and t[-1] - t[i_post_start] >= p.bias_window_s:
        post_t, post_F = t[i_post_start:n], Fc[:, i_post_start:n]
        t_post = _mid(post_t)
        slope = (np.median(post_F, axis=1) - b_pre) / (t_post - t_pre)
        return b_pre, slope, t_pre, "pre-post"
    if pre_t[-1] - pre_t[0] >= p.creep_min_s:
        h = i_pre_end // 2
        m1, m2 = np.median(pre_F[:, :h], axis=1), np.median(pre_F[:, h:], axis=1)
        t1, t2 = _mid(pre_t[:h]), _mid(pre_t[h:])
        # standard error of the slope: two medians of h samples each, noise from differences
        sigma = np.array([_noise(pre_F[a]) for a in range(3)])
        se = 1.2533 * sigma * np.sqrt(2.0 / h) / (t2 - t1)
        if np.any(np.abs(m2 - m1) / (t2 - t1) > p.margin_sigmas * se):
            return 0.5 * (m1 + m2), (m2 - m1) / (t2 - t1), 0.5 * (t1 + t2), "pre-contact"
    return b_pre, np.zeros(3), t_pre, "none"


def _signal(t, Fc, Fd, b0, slope, tb, d):
    """Force along ``d`` (``Fd = F @ d`` precomputed), or its magnitude, minus the bias line."""
    if d is not None:
        return Fd - (b0 @ d) - (t - tb) * (slope @ d)
    dt = t - tb
    acc = np.zeros_like(t)
    for a in range(3):
        g = Fc[a] - b0[a] - dt * slope[a]
        acc += g * g
    return np.sqrt(acc)


def analyse_force(
    series: ForceSeries,
    direction: npt.ArrayLike | None = None,
    *,
    params: ForceParams = ForceParams(),
    sensor_force_n: npt.ArrayLike | None = None,
) -> ForceAnalysis:
    """Bias, noise, onset, push window and resistance of one series (see the module text).

    Parameters
    ----------
    series : ForceSeries
        Force the hand applies to the object, world frame, newtons.
    direction : (3,) array, optional
        Push or pull direction (normalised here). None: the force magnitude is used.
    sensor_force_n : (N, 3) array, optional
        The readings as the sensor gave them (before rotation and sign), where clipping shows
        as repeated exact values; default ``series.force_n``.

    Raises
    ------
    SeriesError
        Fewer samples than the pre-contact and push windows need.
    """
    p = params
    t, F = series.t_s, series.force_n
    n = t.shape[0]
    raw = F if sensor_force_n is None else np.asarray(sensor_force_n, dtype=np.float64)
    if raw.shape != F.shape:
        raise ValidationInputError(f"sensor_force_n: expected {F.shape}, got {raw.shape}")
    d = None if direction is None else _unit(direction)
    n_bias = int(np.searchsorted(t, t[0] + p.bias_window_s))
    need_s = p.bias_window_s + p.min_push_s
    if n < 2 or series.duration_s < need_s or n_bias < _MIN_PRE_SAMPLES:
        hint = ""
        if n >= 2 and series.duration_s > 0 and (n - 1) / series.duration_s < 20:
            hint = f" (rate {(n - 1) / series.duration_s:.3g} Hz: is t in seconds?)"
        if n >= 2 and series.duration_s >= need_s:  # long enough, too sparse at the start
            raise SeriesError(
                f"{series.source}: {n} samples over {series.duration_s:.3g} s, but only "
                f"{n_bias} in the pre-contact window ({p.bias_window_s:g} s), which needs "
                f"≥ {_MIN_PRE_SAMPLES}{hint}"
            )
        raise SeriesError(
            f"{series.source}: {n} samples over {series.duration_s:.3g} s: too short; the "
            f"pre-contact ({p.bias_window_s:g} s, ≥ {_MIN_PRE_SAMPLES} samples) and push "
            f"({p.min_push_s:g} s) windows need {need_s:g} s{hint}"
        )
    rate = 1.0 / float(np.median(np.diff(t)))
    h = max(1, round(p.onset_hold_s * rate))
    w = max(_MIN_WINDOW_SAMPLES, round(p.window_s * rate))
    Fc = np.ascontiguousarray(F.T)
    Fd = F @ d if d is not None else None
    i_pre, i_post = n_bias, None
    seen: set[tuple[int | None, int | None]] = set()
    for _ in range(5):
        b0, slope, tb, creep = _bias_model(t, Fc, i_pre, i_post, p)
        s = _signal(t, Fc, Fd, b0, slope, tb, d)
        base = float(np.median(s[:i_pre]))
        sigma = _noise(s[:i_pre])
        thr = max(p.onset_sigmas * sigma, p.min_contact_n)
        i0, i1 = _runs(s - base > thr, h)
        if i0 is not None:  # back from the threshold crossing to where the force left the noise
            lo = max(0, i0 - round(2.0 * rate))
            quiet = np.flatnonzero(s[lo:i0] - base <= sigma)
            i0 = lo + int(quiet[-1]) + 1 if quiet.size else lo
        if i0 is None or i0 < n_bias or (i0, i1) in seen:
            break
        assert i1 is not None  # _runs finds both ends or neither
        seen.add((i0, i1))
        i_pre = max(n_bias, i0 - h)
        i_post = i1 + h + 1 if i1 + h + 1 < n else None
    creep_v = slope @ d if d is not None else float(np.linalg.norm(slope))
    measured = ForceAnalysis(  # what every outcome has; each adds its own fields
        n_samples=n,
        rate_hz=rate,
        duration_s=series.duration_s,
        n_nan=series.n_nan,
        direction=None if d is None else _xyz(d),
        bias_n=_xyz(b0 + (t[0] - tb) * slope),
        noise_n=sigma,
        contact_threshold_n=thr,
        creep_n_per_s=float(creep_v),
        creep=creep,
    )
    if i0 is None:
        return replace(
            measured,
            problem=f"no contact: the force never rose {thr:.3g} N above the pre-contact "
            f"level for {p.onset_hold_s:g} s",
        )
    if i0 < n_bias:
        return replace(
            measured,
            onset_s=float(t[i0]),
            problem=f"contact at t = {t[i0]:.3g} s, inside the {p.bias_window_s:g} s "
            "pre-contact window: start recording before touching",
        )
    assert i1 is not None  # _runs finds both ends or neither
    x = s[i0 : i1 + 1]
    measured = replace(
        measured,
        onset_s=float(t[i0]),
        contact_end_s=float(t[i1]),
        push_duration_s=float(t[i1] - t[i0]),
    )
    if t[i1] - t[i0] < p.min_push_s or x.shape[0] < w:
        return replace(
            measured,
            problem=f"too short: the push lasted {t[i1] - t[i0]:.3g} s, needs {p.min_push_s:g} s",
        )
    stride = max(1, w // 2)
    med = np.median(sliding_window_view(x, w)[::stride], axis=1)
    k = int(np.argmax(med)) * stride  # then every offset around the coarse maximum
    lo, hi = max(0, k - stride), min(x.shape[0] - w, k + stride)
    fine = np.median(sliding_window_view(x[lo : hi + w], w), axis=1)
    k = lo + int(np.argmax(fine))
    kb = x.shape[0] // w
    blocks = x[: kb * w].reshape(kb, w)
    dev = np.abs(blocks - np.median(blocks, axis=1)[:, None])
    off = np.count_nonzero(dev > max(p.spike_sigmas * sigma, p.min_contact_n), axis=1)
    n_spikes = int(off[off <= w // 4].sum())  # more is a step (the object gave way), not a spike
    return replace(
        measured,
        resistance_n=float(fine.max()),
        peak_s=float(t[i0 + k + w // 2]),
        margin_n=p.margin_sigmas * 1.2533 * sigma / math.sqrt(w),
        n_spikes=n_spikes,
        clipped_n=_clipped(raw[i0 : i1 + 1], thr),
    )


def _clipped(raw: np.ndarray, thr: float) -> float | None:
    """Largest |reading| that ≥ max(5, 1 %) samples of an axis share exactly (a clipped ADC)."""
    a = np.abs(np.ascontiguousarray(raw.T))
    m = a.max(axis=1)
    hits = np.count_nonzero(a == m[:, None], axis=1)
    need = max(5, int(0.01 * raw.shape[0]))
    ok = (hits >= need) & (m > thr)
    return float(m[ok].max()) if ok.any() else None
