"""The fast paths of the shape models give the same bits as the plain formulas they replace."""

import numpy as np
import pytest
from afford.geometry.fit import cylinder, plane, ransac, sphere
from afford.geometry.voxel import column_max, column_min


@pytest.fixture
def cloud():
    rng = np.random.default_rng(3)
    pts = rng.normal(size=(5000, 3))
    nrm = rng.normal(size=(5000, 3))
    return pts, nrm / np.linalg.norm(nrm, axis=1, keepdims=True), rng


def _batches(rng, k=7):
    axis = rng.normal(size=(k, 3))
    axis /= np.linalg.norm(axis, axis=1, keepdims=True)
    return {
        cylinder: {"axis": axis, "axis_point": rng.normal(size=(k, 3)), "radius": rng.random(k)},
        sphere: {"center": rng.normal(size=(k, 3)), "radius": rng.random(k) + 0.2},
        plane: {"normal": axis, "offset": rng.normal(size=k)},
    }


def test_cylinder_residuals_match_the_direct_formula(cloud):
    pts, nrm, rng = cloud
    prm = _batches(rng)[cylinder]
    a, c, r = prm["axis"], prm["axis_point"], prm["radius"]
    v = pts[None, :, :] - c[:, None, :]  # (K, M, 3)
    along = np.einsum("kmj,kj->km", v, a)
    radial = v - along[..., None] * a[:, None, :]
    rho = np.linalg.norm(radial, axis=-1)
    cos = np.abs(np.einsum("kmj,mj->km", radial, nrm)) / rho
    dist, got_cos = cylinder.residuals(prm, pts, nrm)
    np.testing.assert_allclose(dist, np.abs(rho - r[:, None]), atol=1e-12)
    np.testing.assert_allclose(got_cos, cos, atol=1e-9)


@pytest.mark.parametrize("mod", [cylinder, sphere, plane])
def test_distance_is_bitwise_the_residuals(cloud, mod):
    pts, nrm, rng = cloud
    prm = _batches(rng)[mod]
    dist, _ = mod.residuals(prm, pts, nrm)
    assert np.array_equal(mod.distance(prm, pts), dist)


def test_msac_scores_each_inlier_one_minus_squared_ratio():
    dist = np.array([[0.0, 0.5, 1.0, 2.0, 0.5]])
    cos = np.array([[1.0, 1.0, 1.0, 1.0, 0.1]])
    inl, score = ransac.msac(dist, cos, np.ones(5), np.full(5, 0.5))
    assert inl.tolist() == [[True, True, True, False, False]]
    assert score.tolist() == [1.0 + 0.75 + 0.0]


def test_column_extrema_equal_numpy_reductions():
    a = np.random.default_rng(0).normal(size=(1000, 3)).astype(np.float32)
    assert np.array_equal(column_min(a), a.min(axis=0)) and column_min(a).dtype == a.dtype
    assert np.array_equal(column_max(a), a.max(axis=0))
