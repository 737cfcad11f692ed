"""Each force strategy on synthetic series with known answers (noise, bias, late contact,
spikes, saturation, creep), plus the inconclusive cases."""

from __future__ import annotations

import numpy as np
import pytest
from afford.validation import Evidence, ForceSeries, SeriesError, analyse_force, validate
from validation_synth import plan, push_series, series

BIAS = (12.0, -7.0, 30.0)  # a wrist sensor's offset, N


@pytest.mark.parametrize("seed", range(5))
@pytest.mark.parametrize("peak", [25.0, 60.0, 95.0])
def test_resistance_is_the_sustained_peak(peak, seed):
    s = series(peak_n=peak, noise_n=1.0, bias_n=BIAS, seed=seed)
    a = analyse_force(s, (1, 0, 0))
    assert a.resistance_n == pytest.approx(peak, abs=1.5)
    assert a.onset_s == pytest.approx(2.0, abs=0.15)
    assert np.allclose(a.bias_n, BIAS, atol=0.3)
    assert a.noise_n == pytest.approx(1.0, rel=0.15)


def test_1a_support_resists_at_the_robot_limit():
    s = series(peak_n=100.0, behaviour="hold", direction=(0, 0, -1), noise_n=1.0, bias_n=BIAS)
    e = validate(s, plan("1a", 100.0, (0, 0, -1)), force_limit_n=100.0)
    assert e.decision == "validated", e.reason
    assert e.quality.saturated and e.quality.saturation == "limit"
    assert e.value == pytest.approx(100.0, abs=1.5)


def test_1a_refuted_when_it_gives_way():
    s = series(peak_n=55.0, direction=(0, 0, -1), noise_n=1.0, bias_n=BIAS)
    e = validate(s, plan("1a", 100.0, (0, 0, -1)), force_limit_n=100.0)
    assert e.decision == "refuted"
    assert "gave way at 5" in e.reason
    assert not e.quality.saturated


def test_1b_push_gives_way():
    e = validate(series(peak_n=40.0, noise_n=1.0, bias_n=BIAS), plan("1b", 80.0))
    assert e.decision == "validated", e.reason
    assert e.value == pytest.approx(40.0, abs=1.5)


def test_1b_refuted_at_the_force_limit():
    s = series(peak_n=100.0, behaviour="hold", noise_n=1.0)
    e = validate(s, plan("1b", 80.0), force_limit_n=100.0)
    assert e.decision == "refuted"
    assert e.quality.saturation == "limit"
    assert "did not give way" in e.reason


def test_1b_limit_below_threshold_is_inconclusive():
    s = series(peak_n=60.0, behaviour="hold", noise_n=0.5)
    e = validate(s, plan("1b", 80.0), force_limit_n=60.0)
    assert e.decision == "inconclusive"
    assert "untested" in e.reason


def test_2a_hold_pull_resists():
    d = (0.0, 0.6, -0.8)
    s = series(peak_n=100.0, behaviour="hold", direction=d, noise_n=1.0, bias_n=BIAS)
    assert validate(s, plan("2a", 100.0, d)).decision == "validated"
    s = series(peak_n=70.0, direction=d, noise_n=1.0, bias_n=BIAS)
    assert validate(s, plan("2a", 100.0, d)).decision == "refuted"


def test_2b_lift_along_up():
    # a 5 kg box: the force rises to m g and stays there once it is off the table
    s = series(peak_n=5 * 9.81, behaviour="hold", direction=(0, 0, 1), noise_n=1.0, bias_n=BIAS)
    e = validate(s, plan("2b", 100.0, (0, 0, 1)), force_limit_n=100.0)
    assert e.decision == "validated"
    assert e.value == pytest.approx(49.05, abs=1.5)
    heavy = series(peak_n=100.0, behaviour="hold", direction=(0, 0, 1), noise_n=1.0)
    assert validate(heavy, plan("2b", 100.0, (0, 0, 1)), force_limit_n=100.0).decision == "refuted"


def test_without_direction_the_magnitude_is_used():
    d = np.array([0.3, -0.5, 0.81])
    s = series(peak_n=50.0, direction=d, noise_n=0.5, bias_n=BIAS)
    e = validate(s, plan("2b", 100.0, None))
    assert e.direction is None and e.decision == "validated"
    assert e.value == pytest.approx(50.0, abs=1.5)


def test_direction_argument_overrides_the_plan():
    s = series(peak_n=50.0, direction=(0, 1, 0))
    wrong = validate(s, plan("1b", 80.0, (1, 0, 0)))
    right = validate(s, plan("1b", 80.0, (1, 0, 0)), direction=(0, 2, 0))
    assert wrong.decision == "inconclusive" and "no contact" in wrong.reason
    assert right.decision == "validated" and right.direction == (0.0, 1.0, 0.0)


def test_late_contact():
    s = series(peak_n=40.0, onset_s=7.5, noise_n=1.0, bias_n=BIAS)
    a = analyse_force(s, (1, 0, 0))
    assert a.onset_s == pytest.approx(7.5, abs=0.15)
    assert a.resistance_n == pytest.approx(40.0, abs=1.5)


def test_spikes_do_not_count_as_resistance():
    t, f = push_series(peak_n=40.0, noise_n=0.5)
    f[4000, 0] += 400.0  # one-sample glitch during the push
    f[6000:6004, 0] += 150.0  # a 4 ms burst
    f[500, 0] += 300.0  # and one before contact
    e = validate(ForceSeries.from_arrays(t, f), plan("1b", 80.0))
    assert e.decision == "validated"
    assert e.value == pytest.approx(40.0, abs=1.5)
    assert e.quality.n_spikes >= 5
    assert e.quality.onset_s == pytest.approx(2.0, abs=0.15)


def test_sensor_clipping_below_threshold_is_inconclusive():
    t, f = push_series(peak_n=120.0, behaviour="hold", noise_n=0.5)
    f[:, 0] = np.minimum(f[:, 0], 70.0)  # the sensor saturates at 70 N
    e = validate(ForceSeries.from_arrays(t, f), plan("1b", 80.0))
    assert e.decision == "inconclusive" and e.quality.saturation == "sensor"
    f[:, 0] = np.minimum(push_series(peak_n=120.0, behaviour="hold")[1][:, 0], 90.0)
    e = validate(ForceSeries.from_arrays(t, f), plan("1b", 80.0))
    assert e.decision == "refuted" and e.quality.saturation == "sensor"


@pytest.mark.parametrize("release", [True, False])
def test_slow_creep_is_removed(release):
    # 1.5 N/s thermal drift: 12 N by the peak at 8 s, enough to push 70 N over ϑ = 80 N
    kw = {"peak_n": 70.0, "onset_s": 6.6, "ramp_n_per_s": 50.0, "creep_n_per_s": (1.5, 0.0, 0.4)}
    kw.update(release_s=8.6 if release else None, noise_n=0.5)
    s = series(**kw)
    e = validate(s, plan("1b", 80.0))
    assert e.decision == "validated", e.reason
    assert e.value == pytest.approx(70.0, abs=1.5)
    assert e.quality.creep_n_per_s == pytest.approx(1.5, abs=0.1)
    assert e.quality.creep == ("pre-post" if release else "pre-contact")


def test_no_contact():
    e = validate(series(peak_n=0.0, noise_n=0.5), plan("1b", 80.0))
    assert e.decision == "inconclusive" and e.reason.startswith("no contact")
    assert e.value is None


def test_contact_inside_the_pre_contact_window():
    e = validate(series(peak_n=40.0, onset_s=0.05), plan("1b", 80.0))
    assert e.decision == "inconclusive" and "pre-contact window" in e.reason


def test_push_too_short():
    t, f = push_series(peak_n=40.0, ramp_n_per_s=4000.0, release_s=2.05, noise_n=0.2)
    e = validate(ForceSeries.from_arrays(t, f), plan("1b", 80.0))
    assert e.decision == "inconclusive" and e.reason.startswith("too short")


def test_too_noisy():
    e = validate(series(peak_n=40.0, noise_n=12.0), plan("1b", 80.0))
    assert e.decision == "inconclusive" and e.reason.startswith("too noisy")


def test_near_threshold_is_inconclusive_not_a_coin_flip():
    # ϑ 100 N: reach = 97 N; a 96.9 N peak with 3 N noise is within the margin
    e = validate(series(peak_n=96.9, noise_n=3.0), plan("1a", 100.0))
    assert e.decision == "inconclusive" and "noise margin" in e.reason


def test_series_shorter_than_the_windows_is_rejected():
    t, f = push_series(peak_n=40.0, duration_s=0.25)
    with pytest.raises(SeriesError, match="too short"):
        validate(ForceSeries.from_arrays(t, f, source="short.csv"), plan("1b", 80.0))
    t, f = push_series(peak_n=40.0, rate_hz=20.0)  # 4 samples in the pre-contact window
    with pytest.raises(SeriesError, match=r"short\.csv: 200 samples"):
        validate(ForceSeries.from_arrays(t, f, source="short.csv"), plan("1b", 80.0))


def test_series_sparse_at_the_start_says_so():  # said "too short" of an 8 s series
    t, f = push_series(peak_n=40.0, duration_s=8.0, rate_hz=50.0)
    f[3, 1] = np.nan  # one dropped row leaves 9 samples in the first 0.2 s
    with pytest.raises(SeriesError, match=r"399 samples over 7.98 s, but only 9 in the pre-con"):
        validate(ForceSeries.from_arrays(t, f, source="sparse.csv"), plan("1b", 80.0))


def test_sensor_frame_and_reaction_sign():
    # a wrist sensor turned 90 deg about z reports the reaction: -R^T f
    s_world = series(peak_n=40.0, noise_n=0.5, seed=3)
    q = (0.0, 0.0, np.sin(np.pi / 4), np.cos(np.pi / 4))
    R = np.array([[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]])  # R_world_sensor
    f_sensor = -(s_world.force_n @ R)  # (R^T f)^T = f^T R
    s_sensor = ForceSeries.from_arrays(s_world.t_s, f_sensor)
    a = validate(s_world, plan("1b", 80.0))
    b = validate(s_sensor, plan("1b", 80.0), frame="sensor", q_world_sensor_xyzw=q, sign="reaction")
    assert b.decision == a.decision == "validated"
    assert b.value == pytest.approx(a.value, abs=1e-9)
    unrotated = validate(s_sensor, plan("1b", 80.0))
    assert unrotated.decision == "inconclusive"


def test_evidence_json_round_trip():
    e = validate(series(peak_n=40.0), plan("1b", 80.0), hypothesis="push-4")
    back = Evidence.from_json(e.to_json())
    assert back == e


def test_time_in_milliseconds_gets_a_hint():
    t, f = push_series(peak_n=40.0)
    with pytest.raises(SeriesError, match="is t in seconds"):
        validate(ForceSeries.from_arrays(t * 1000.0, f), plan("1b", 80.0))


def test_evidence_a_robot_computed_itself():
    from afford.validation import Belief, ValidationInputError, update_confidence

    e = Evidence.from_json({"strategy": "1b", "decision": "validated", "reason": "robot says"})
    assert (e.measure, e.unit, e.value, e.weight) == ("resistance", "N", None, 1.0)
    assert update_confidence(Belief("push-4"), e).confidence == pytest.approx(0.85)
    with pytest.raises(ValidationInputError, match="body: decision 'maybe'"):
        Evidence.from_json({"strategy": "1b", "decision": "maybe", "reason": "?"}, source="body")
    with pytest.raises(ValidationInputError, match="body: unknown field 'colour'"):
        Evidence.from_json(
            {"strategy": "3", "decision": "refuted", "reason": "?", "colour": 1}, source="body"
        )
