"""fit._lsq.solve reaches scipy.optimize.least_squares' minimum of the same robust cost."""

import numpy as np
import pytest
from afford.geometry.fit import _lsq
from scipy.optimize import least_squares


def _circle_problem(seed: int):
    rng = np.random.default_rng(seed)
    n = 1500
    th = rng.uniform(0, np.pi, n)
    pts = np.c_[0.1 * np.cos(th), 0.1 * np.sin(th)] + rng.normal(0, 0.002, (n, 2))
    pts[:150] += rng.normal(0, 0.05, (150, 2))  # clutter the robust losses must discount

    def fun(x):
        return np.linalg.norm(pts - x[:2], axis=1) - x[2]

    def jac(x):
        v = pts - x[:2]
        r = np.linalg.norm(v, axis=1)
        return np.c_[-v / r[:, None], -np.ones(n)]

    return fun, jac, np.array([0.01, -0.01, 0.08])


@pytest.mark.parametrize("loss", ["linear", "soft_l1", "cauchy"])
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_same_minimum_as_scipy(loss, seed):
    fun, jac, x0 = _circle_problem(seed)
    want = least_squares(fun, x0, jac=jac, method="trf", loss=loss, f_scale=0.003)
    got = _lsq.solve(fun, jac, x0, loss=loss, f_scale=0.003)
    np.testing.assert_allclose(got.x, want.x, atol=1e-7)
    np.testing.assert_allclose(got.fun, fun(got.x))
    assert got.nfev <= 3 * want.nfev


def test_max_nfev_bounds_the_evaluations():
    fun, jac, x0 = _circle_problem(0)
    assert _lsq.solve(fun, jac, x0, loss="cauchy", f_scale=0.003, max_nfev=3).nfev <= 3


def test_unknown_loss_is_refused():
    fun, jac, x0 = _circle_problem(0)
    with pytest.raises(ValueError, match="loss"):
        _lsq.solve(fun, jac, x0, loss="huber")
