"""The compiled percentile spreads of the plane properties (`afford.geometry._spread_kernels`)
against numpy's percentiles and the numpy rectangle search, bit for bit."""

import numpy as np
import pytest
from afford.geometry._spread_kernels import percentile_pair, rectangle_best
from afford.geometry.properties import SPREAD_PERCENT, _percentiles, _ranks, _rectangle_axis


def _rows(rng, trial):
    n = int(rng.integers(2, 6000))
    kind = trial % 5
    if kind == 0:
        return rng.normal(size=(2, n))
    if kind == 1:
        return rng.uniform(size=(2, n)).round(2)  # many ties
    if kind == 2:
        return np.cumsum(rng.normal(size=(2, n)), axis=1)  # scan-ordered, drifting
    if kind == 3:
        return np.sort(rng.normal(size=(2, n)), axis=1)[:, ::-1]  # every value a new minimum
    return rng.integers(0, 5, (2, n)).astype(float)


def test_percentile_pair_equals_numpys_to_the_bit():
    rng = np.random.default_rng(7)
    for trial in range(400):
        a = _rows(rng, trial)
        ranks = _ranks(a.shape[1], SPREAD_PERCENT)
        assert ranks is not None
        for row in a:
            low, high = np.percentile(row, SPREAD_PERCENT)
            got = percentile_pair(np.ascontiguousarray(row), *ranks)
            assert got[0] == low and got[1] == high, (trial, len(row))
        # the one- and two-row calls of the properties take the compiled path
        want_low, want_high = np.percentile(a, SPREAD_PERCENT, axis=1)
        got_low, got_high = _percentiles(a, SPREAD_PERCENT)
        assert np.array_equal(got_low, want_low) and np.array_equal(got_high, want_high)
        got_low, got_high = _percentiles(a[:1], SPREAD_PERCENT)
        assert np.array_equal(got_low, want_low[:1]) and np.array_equal(got_high, want_high[:1])


def test_ranks_refuse_a_single_value_and_bad_ranks_raise():
    assert _ranks(1, SPREAD_PERCENT) is None
    with pytest.raises(ValueError):
        percentile_pair(np.zeros(3), 0, 2, 0.0, 0.0)  # the high rank's neighbour is missing
    with pytest.raises(ValueError):
        rectangle_best(np.zeros(3), np.zeros(4), np.ones(1), np.zeros(1), 0, 0, 0.0, 0.0)


def _numpy_best(u, v, angles):
    c, s = np.cos(angles)[:, None], np.sin(angles)[:, None]
    low_a, high_a = np.percentile(c * u + s * v, SPREAD_PERCENT, axis=1)
    low_b, high_b = np.percentile(-s * u + c * v, SPREAD_PERCENT, axis=1)
    return int(np.argmin((high_a - low_a) * (high_b - low_b)))


def test_rectangle_best_equals_the_numpy_search():
    rng = np.random.default_rng(3)
    for trial in range(60):
        n = int(rng.integers(2, 5000))
        uv = rng.uniform(-1, 1, (n, 2)) * rng.uniform(0.1, 2.0, 2)
        if trial % 3 == 1:
            uv = uv.round(2)  # ties
        if trial % 3 == 2:
            uv = uv[np.argsort(uv[:, 0])]  # scan-ordered
        t = rng.uniform(0, np.pi)
        rot = np.array([[np.cos(t), -np.sin(t)], [np.sin(t), np.cos(t)]])
        u, v = (uv @ rot.T).T.copy()
        angles = np.deg2rad(np.arange(0.0, 90.0, 2.0))
        got = rectangle_best(u, v, np.cos(angles), np.sin(angles), *_ranks(n, SPREAD_PERCENT))
        assert got == _numpy_best(u, v, angles), trial


def test_rectangle_axis_finds_the_sides_of_a_rotated_square():
    rng = np.random.default_rng(5)
    t = np.deg2rad(31.0)
    side = np.array([np.cos(t), np.sin(t), 0.0])
    other = np.array([-np.sin(t), np.cos(t), 0.0])
    st = rng.uniform(-0.5, 0.5, (6000, 2))
    q = st[:, :1] * side + st[:, 1:] * other
    axis = _rectangle_axis(q, np.array([1.0, 0, 0]), np.array([0, 1.0, 0]))
    assert min(abs(axis @ side), abs(axis @ other)) < np.sin(
        np.deg2rad(1.0)
    )  # 0.5 % spreads of 6000 points


def test_rectangle_best_from_chained_bounds_equals_the_numpy_search():
    # the heaps of each angle start from where the points held at the angle before project
    # now; ties, repeated points and a centre off the middle exercise the fallbacks
    rng = np.random.default_rng(11)
    for trial in range(150):
        n = int(rng.integers(2, 9000))
        uv = rng.uniform(-1, 1, (n, 2)) * rng.uniform(0.05, 3.0, 2)
        kind = trial % 5
        if kind == 1:
            uv = rng.integers(-3, 4, (n, 2)) * 0.01  # few distinct values
        if kind == 2:
            uv[: n // 2] = uv[0]  # half the points on one
        if kind == 3:
            uv = rng.normal(size=(n, 2)) * rng.uniform(0.1, 2, 2) + 3.0  # off the origin
        u, v = (np.ascontiguousarray(x, dtype=np.float64) for x in uv.T)
        ranks = _ranks(n, SPREAD_PERCENT)
        coarse = np.deg2rad(np.arange(0.0, 90.0, 2.0))
        fine = np.deg2rad(rng.uniform(0, 90) + np.arange(-2.0, 2.01, 0.25))
        scattered = rng.uniform(0, 2 * np.pi, int(rng.integers(1, 20)))
        for angles in (coarse, fine, scattered):
            got = rectangle_best(u, v, np.cos(angles), np.sin(angles), *ranks)
            assert got == _numpy_best(u, v, angles), (trial, kind, n)
