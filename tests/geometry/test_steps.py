"""Step-edge splitting of one plane fit into parallel layers (`afford.geometry.steps`)."""

import numpy as np
import pytest
from afford.geometry.decompose import split_steps


def _front(rng, *, proud_m, sigma_m, panels=((-0.77, -0.03), (0.03, 0.77)), density=40000):
    """A 1.6 x 0.9 m carcass front at y = 0 with panels standing ``proud_m`` in front of it."""
    n = int(density * 1.6 * 0.9)
    x, z = rng.uniform(-0.8, 0.8, n), rng.uniform(0.0, 0.9, n)
    panel = np.full(n, -1)
    for k, (x0, x1) in enumerate(panels):
        panel[(x >= x0) & (x <= x1) & (z >= 0.12) & (z <= 0.86)] = k
    y = np.where(panel >= 0, -proud_m, 0.0) + rng.normal(0.0, sigma_m, n)
    return np.c_[x, y, z], panel


def test_panels_proud_of_their_carcass_are_split_into_layers():
    rng = np.random.default_rng(1)
    pts, panel = _front(rng, proud_m=0.02, sigma_m=0.005)
    layer = split_steps(pts, np.array([0.0, -1.0, 0.0]), -0.01)
    assert layer.max() == 2  # two panels and the carcass
    for k in (0, 1):
        got = np.bincount(layer[panel == k]).argmax()
        assert np.mean(layer[panel == k] == got) > 0.97
    # the 12 cm plinth is a layer of its own; the 3-6 cm reveals round the panels are edge
    # cells (points of both layers) and go to the nearest layer
    plinth = (panel < 0) & (pts[:, 2] < 0.1)
    carcass = np.bincount(layer[plinth]).argmax()
    assert carcass not in {np.bincount(layer[panel == k]).argmax() for k in (0, 1)}
    assert np.mean(layer[plinth] == carcass) > 0.95


@pytest.mark.parametrize("sigma_m", [0.002, 0.005, 0.02])
def test_a_flat_plane_is_not_split(sigma_m):
    rng = np.random.default_rng(2)
    pts, _ = _front(rng, proud_m=0.0, sigma_m=sigma_m)
    assert (split_steps(pts, np.array([0.0, -1.0, 0.0]), 0.0) == 0).all()


def test_a_step_smaller_than_step_m_does_not_split():
    rng = np.random.default_rng(3)
    pts, _ = _front(rng, proud_m=0.004, sigma_m=0.003)
    assert (split_steps(pts, np.array([0.0, -1.0, 0.0]), 0.0, step_m=0.01) == 0).all()


def test_too_few_points_returns_one_layer():
    pts = np.random.default_rng(4).normal(size=(50, 3))
    assert (split_steps(pts, np.array([0.0, 0.0, 1.0]), 0.0) == 0).all()
