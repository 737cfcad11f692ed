"""Single-shape RANSAC fits: accuracy under noise, outliers, far offsets, float32, any axis."""

import numpy as np
import pytest
from afford.geometry.fit.ransac import fit_shape


def _random_unit(rng):
    v = rng.normal(size=3)
    return v / np.linalg.norm(v)


def _frame(axis):
    helper = np.array([1.0, 0, 0]) if abs(axis[0]) < 0.9 else np.array([0, 1.0, 0])
    u = np.cross(axis, helper)
    u /= np.linalg.norm(u)
    return u, np.cross(axis, u)


def _cylinder_points(rng, axis, point, radius, n=3000, arc=np.pi, noise=0.001):
    u, v = _frame(axis)
    th = rng.uniform(0, arc, n)
    t = rng.uniform(-0.3, 0.3, n)
    radial = np.cos(th)[:, None] * u + np.sin(th)[:, None] * v
    pts = point + t[:, None] * axis + radius * radial + rng.normal(0, noise, (n, 1)) * radial
    return pts, radial


def _with_outliers(rng, pts, nrm, frac=0.2):
    k = int(frac * len(pts))
    lo, hi = pts.min(0) - 0.2, pts.max(0) + 0.2
    out = rng.uniform(lo, hi, (k, 3))
    on = np.array([_random_unit(rng) for _ in range(k)])
    return np.r_[pts, out], np.r_[nrm, on]


@pytest.mark.parametrize("offset", [0.0, 1000.0])
@pytest.mark.parametrize("trial", range(4))
def test_cylinder_random_axis_noise_outliers(offset, trial):
    rng = np.random.default_rng(trial)
    axis = _random_unit(rng)
    point = rng.normal(size=3) + offset
    pts, nrm = _cylinder_points(rng, axis, point, 0.05)
    pts, nrm = _with_outliers(rng, pts, nrm)
    fit = fit_shape("cylinder", pts, nrm, threshold_m=0.004, rng=trial)
    assert fit, fit
    assert abs(fit.params["radius"] - 0.05) / 0.05 < 0.02
    assert abs(abs(fit.params["axis"] @ axis) - 1) < 1e-3  # < 2.6 deg
    # the axis point lies on the true axis
    d = fit.params["axis_point"] - point
    assert np.linalg.norm(d - (d @ axis) * axis) < 0.003
    assert fit.count >= 0.9 * 3000


@pytest.mark.parametrize("dtype", [np.float32, np.float64])
def test_plane_far_offset_and_float32(dtype):
    rng = np.random.default_rng(3)
    normal = _random_unit(rng)
    u, v = _frame(normal)
    ab = rng.uniform(-1, 1, (4000, 2))
    pts = 500.0 + ab[:, :1] * u + ab[:, 1:] * v + rng.normal(0, 0.002, (4000, 1)) * normal
    nrm = np.tile(normal, (4000, 1)) + rng.normal(0, 0.05, (4000, 3))
    fit = fit_shape("plane", pts.astype(dtype), nrm.astype(dtype), threshold_m=0.006, rng=0)
    assert fit
    n = fit.params["normal"]
    assert np.degrees(np.arccos(min(1.0, abs(n @ normal)))) < 0.5
    centre = pts.mean(0)
    assert abs(n @ centre + fit.params["offset"]) < 0.002


def test_sphere_cap_with_outliers():
    rng = np.random.default_rng(5)
    d = rng.normal(size=(3000, 3))
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    d = d[d[:, 2] > 0.2]
    centre = np.array([3.0, -2.0, 1.0])
    pts = centre + (0.11 + rng.normal(0, 0.001, (len(d), 1))) * d
    pts, nrm = _with_outliers(rng, pts, d)
    fit = fit_shape("sphere", pts, nrm, threshold_m=0.004, rng=1)
    assert fit
    assert abs(fit.params["radius"] - 0.11) / 0.11 < 0.02
    assert np.linalg.norm(fit.params["center"] - centre) < 0.005


def test_deterministic_for_a_seed():
    rng = np.random.default_rng(9)
    pts, nrm = _cylinder_points(rng, _random_unit(rng), np.zeros(3), 0.03)
    a = fit_shape("cylinder", pts, nrm, threshold_m=0.003, rng=42)
    b = fit_shape("cylinder", pts, nrm, threshold_m=0.003, rng=42)
    assert a.params["radius"] == b.params["radius"]
    assert np.array_equal(a.inliers, b.inliers)


def test_failures_are_falsy_and_say_why():
    few = fit_shape("cylinder", np.zeros((3, 3)), np.ones((3, 3)), threshold_m=0.01)
    assert not few and "3 points" in few.reason
    bad = fit_shape("cone", np.zeros((30, 3)), np.ones((30, 3)), threshold_m=0.01)
    assert not bad and "unknown shape" in bad.reason
    rng = np.random.default_rng(0)
    noise = fit_shape(
        "sphere",
        rng.uniform(-1, 1, (500, 3)),
        rng.normal(size=(500, 3)),
        threshold_m=0.001,
        radius_range_m=(0.01, 0.05),
    )
    assert not noise
