"""The refits' compiled element-wise loops (`_lsq_kernels`) against the numpy they replace, to
the bit, and numpy's OpenBLAS thread count restored after `_blas.one_thread` (issue 14)."""

import numpy as np
import pytest
from afford.geometry import _blas
from afford.geometry.fit import _lsq, cylinder, sphere
from afford.geometry.fit import _lsq_kernels as k


def _cloud(m, seed):
    rng = np.random.default_rng(seed)
    return rng.normal(size=(m, 3)) * rng.uniform(1e-3, 3.0, size=(m, 1))


@pytest.mark.parametrize("scale", [1e-4, 3e-3, 0.2])
def test_soft_l1_rows_is_the_numpy_loss(scale):
    f = _cloud(3000, 1)[:, 0] * 0.01
    z = (f / scale) ** 2
    t = 1.0 + z
    root = np.sqrt(t)
    rho1 = 1.0 / root
    j = np.sqrt(np.maximum(rho1 + 2.0 * (-0.5 * t**-1.5) * z, _lsq._EPS))
    cost, f_row, j_row = _lsq._loss(f, "soft_l1", scale)
    assert cost == 0.5 * scale * scale * float((2.0 * (root - 1.0)).sum())
    assert np.array_equal(f_row, rho1 / j) and np.array_equal(j_row, j)


def test_cylinder_loops_are_the_numpy_residuals_and_jacobian():
    vec = _cloud(2000, 2)
    axis = np.array([0.3, -0.5, 0.8])
    axis /= np.sqrt(axis @ axis)
    u0, v0 = cylinder.orthonormal(axis)
    along = vec @ axis
    out = np.empty(len(vec))
    k.cylinder_residuals(np.einsum("ij,ij->i", vec, vec), along, 0.25, out)
    rho2 = np.einsum("ij,ij->i", vec, vec) - along * along
    assert np.array_equal(out, np.sqrt(np.maximum(rho2, 0.0)) - 0.25)
    radial = vec - np.outer(along, axis)
    e_ref = radial / np.maximum(np.linalg.norm(radial, axis=1), 1e-12)[:, None]
    e = np.empty_like(vec)
    k.cylinder_radial_units(vec, along, axis, e)
    assert np.array_equal(e, e_ref)
    eu, ev, norm = e @ u0, e @ v0, 1.0173
    jac = np.empty((len(vec), 5))
    k.cylinder_jacobian(along, eu, ev, norm, jac)
    ref = np.column_stack([-along * eu / norm, -along * ev / norm, -eu, -ev, -np.ones(len(eu))])
    assert np.array_equal(jac, ref)


def test_sphere_loops_are_the_numpy_residuals_and_jacobian():
    pts = _cloud(2000, 3)
    centre = np.array([0.1, -0.2, 0.3])
    vec, length = np.empty_like(pts), np.empty(len(pts))
    k.row_lengths(pts, centre, vec, length)
    assert np.array_equal(vec, pts - centre)
    assert np.array_equal(length, np.linalg.norm(pts - centre, axis=1))
    jac = np.empty((len(pts), 4))
    k.sphere_jacobian(vec, length, jac)
    assert np.array_equal(jac[:, :3], -vec / np.maximum(length, 1e-12)[:, None])
    assert (jac[:, 3] == -1.0).all()


def test_refits_recover_the_shapes():
    rng = np.random.default_rng(4)
    t = rng.uniform(0, 2 * np.pi, 1200)
    h = rng.uniform(-0.3, 0.3, 1200)
    pts = np.c_[0.05 * np.cos(t), 0.05 * np.sin(t), h] + rng.normal(0, 5e-4, (1200, 3))
    start = {"axis": np.array([0.05, 0.0, 1.0]) / np.hypot(0.05, 1.0),
             "axis_point": np.array([0.004, -0.003, 0.0]), "radius": 0.06}  # fmt: skip
    fit = cylinder.refine(pts, pts, start)
    assert abs(fit["radius"] - 0.05) < 1e-3 and abs(fit["axis"][2]) > 0.999
    d = rng.normal(size=(1500, 3))
    ball = 0.2 * d / np.linalg.norm(d, axis=1, keepdims=True) + [1.0, 2.0, 3.0]
    fit = sphere.refine(ball, ball, {"center": np.array([1.02, 1.97, 3.01]), "radius": 0.25})
    assert abs(fit["radius"] - 0.2) < 1e-6 and np.allclose(fit["center"], [1, 2, 3], atol=1e-6)


def test_one_thread_restores_the_thread_count():
    found = _blas._numpy_openblas()
    if found is None:
        pytest.skip("numpy's BLAS is not an OpenBLAS this module finds")
    get, _ = found
    before = get()
    with _blas.one_thread():
        assert get() == 1
    assert get() == before
