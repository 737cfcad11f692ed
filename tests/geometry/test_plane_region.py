"""The plane area's closing and the cross products of `afford.geometry.properties` against
scipy's closing and numpy's cross product, bit for bit."""

import numpy as np
from afford.geometry.properties import _close_3x3, _cross
from scipy.ndimage import binary_closing


def test_closing_is_scipys_with_the_outside_empty():
    rng = np.random.default_rng(2)
    for trial in range(200):
        shape = tuple(int(x) for x in rng.integers(1, 40, 2))
        grid = rng.random(shape) < rng.uniform(0.05, 0.95)
        want = binary_closing(grid, structure=np.ones((3, 3), bool))
        assert np.array_equal(_close_3x3(grid), want), (trial, shape)


def test_cross_is_numpys_to_the_bit():
    rng = np.random.default_rng(4)
    for _ in range(2000):
        a, b = rng.normal(size=(2, 3)) * rng.uniform(1e-3, 1e3, (2, 1))
        assert _cross(a, b).tobytes() == np.cross(a, b).tobytes()
