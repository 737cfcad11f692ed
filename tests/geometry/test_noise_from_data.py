"""The noise scale of a bare cloud from its own data, and quantisation terraces."""

import numpy as np
import pytest
from afford.geometry.decompose import ExtractParams
from afford.geometry.decompose._fits import _Found
from afford.geometry.decompose.terraces import merge_terraces, terrace_step
from afford.geometry.noise import NOISE_MODELS, noise_from_data

KINECT = NOISE_MODELS["kinect"]


def _noisy_plane(rng, z_m, n=40000, size_m=2.0):
    """A wall facing the sensor with the model's noise at range ``z_m`` along its normal."""
    uv = rng.uniform(0, size_m, (n, 2))
    h = rng.normal(0.0, float(KINECT.sigma(z_m)), n)
    return np.column_stack([uv, h])


@pytest.mark.parametrize("z_m", [1.0, 2.0, 3.5])
def test_range_of_a_flat_wall_is_read_from_its_scatter(z_m):
    pts = _noisy_plane(np.random.default_rng(0), z_m)
    z = noise_from_data(pts, KINECT)
    assert abs(np.median(z) / z_m - 1) < 0.12


def test_two_walls_at_different_ranges_are_told_apart():
    rng = np.random.default_rng(1)
    near, far = _noisy_plane(rng, 1.2), _noisy_plane(rng, 3.2)
    far[:, 0] += 3.0  # side by side, 1 m apart
    z = noise_from_data(np.vstack([near, far]), KINECT)
    assert np.median(z[: len(near)]) < 1.5 < 2.8 < np.median(z[len(near) :])


def test_terrace_step_reads_multiples_of_one_step():
    assert terrace_step(np.array([0.0, 0.05, 0.151, 0.10])) == pytest.approx(0.05, abs=2e-3)
    assert terrace_step(np.array([0.0, 0.05, 0.08])) is None  # 0.05 is 1.67 gaps of 0.03
    assert terrace_step(np.array([0.3])) is None


def test_terraces_merge_into_the_wall_they_sample():
    """A wall seen at 3.5 m, 25° off the optical axis, with depths quantised to the Kinect step:
    the terraces, found as separate planes along the optical axis, become one plane with the
    wall's normal."""
    rng = np.random.default_rng(2)
    step = KINECT.quant_per_m * 3.5**2
    tilt = np.deg2rad(25.0)
    wall_n = np.array([np.sin(tilt), 0.0, np.cos(tilt)])  # camera looks along z
    u = rng.uniform(-0.6, 0.6, 30000)
    v = rng.uniform(-0.5, 0.5, 30000)
    depth = 3.5 - np.tan(tilt) * u
    depth = np.round(depth / step) * step + rng.normal(0, 0.002, len(u))
    pts = np.column_stack([u, v, depth])
    levels = np.round((pts[:, 2] - 3.5) / step).astype(int)
    found = []
    for k in np.unique(levels):
        idx = np.flatnonzero(levels == k)
        params = {"normal": np.array([0.0, 0.0, 1.0]), "offset": -float(np.median(pts[idx, 2]))}
        found.append(_Found("plane", params, idx, None, 0, 0))
    assert len(found) >= 4
    merged = merge_terraces(found, pts, ExtractParams())
    assert len(merged) == 1
    cos = abs(float(merged[0].params["normal"] @ wall_n))
    assert np.degrees(np.arccos(min(cos, 1.0))) < 1.0
    assert len(merged[0].raw) == len(pts)


def test_parallel_planes_off_the_step_are_not_terraces():
    """A shelf of boards 7 cm apart at 1 m (a step of 3 mm there) stays apart."""
    rng = np.random.default_rng(3)
    found, pts = [], []
    for k in range(3):
        p = np.column_stack([rng.uniform(0, 0.5, 3000), rng.uniform(0, 0.3, 3000),
                             np.full(3000, 0.07 * k) + rng.normal(0, 0.001, 3000)])  # fmt: skip
        p[:, 1] += 0.03 * k  # boards touch in plan, so only the step test separates them
        idx = np.arange(len(p)) + 3000 * k
        pts.append(p)
        found.append(_Found("plane", {"normal": np.array([0, 0, 1.0]), "offset": -0.07 * k},
                            idx, None, 0, 0))  # fmt: skip
    merged = merge_terraces(found, np.vstack(pts), ExtractParams())
    assert len(merged) == 3


def test_the_range_field_gives_the_same_range_at_the_points_and_a_default_elsewhere():
    rng = np.random.default_rng(4)
    pts = _noisy_plane(rng, 2.5)
    field = noise_from_data(pts, KINECT, field=True)
    assert np.array_equal(field(pts), noise_from_data(pts, KINECT))
    far = field(np.array([[50.0, 50.0, 50.0]]))
    assert far[0] == pytest.approx(np.median(field.range_m))
