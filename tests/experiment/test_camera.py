"""The head camera: ray-cast depth in the world frame, fused into a Scene afford can extract."""

from __future__ import annotations

import numpy as np
import pytest

pytest.importorskip("mujoco")

from afford.experiment.camera import HeadCamera, perceive
from afford.experiment.world import make_scenario, make_world
from afford.geometry.synthetic import NOISELESS


def test_noiseless_depth_lands_on_the_floor_and_the_box():
    world = make_world(make_scenario("box"))
    cam = HeadCamera(width_px=80, height_px=60, n_views=2, noise=NOISELESS)
    scene = perceive(world, cam)
    assert scene.n_points == 2 * 80 * 60
    assert scene.camera_origins.shape == (2, 3)
    p = scene.points[scene.valid]
    floor = p[np.abs(p[:, 2]) < 1e-6]
    assert len(floor) > 0.2 * len(p)
    # the box (40 x 50 x 40 cm at x = 0, y = 1.1): its top face at 0.4 m
    on_box = (np.abs(p[:, 0]) < 0.19) & (np.abs(p[:, 1] - 1.1) < 0.24) & (p[:, 2] > 0.01)
    assert on_box.sum() > 20
    assert np.max(p[on_box, 2]) == pytest.approx(0.4, abs=1e-3)  # resting: contact sinks it 0.1 mm
    # the hands (group 3) are invisible to the head camera: nothing is seen near them
    near_hand = np.linalg.norm(p - [0.3, 0.2, 1.0], axis=1) < 0.1
    assert not near_hand.any()


def test_kinect_noise_is_seeded():
    world = make_world(make_scenario("box"))
    cam = HeadCamera(width_px=64, height_px=48, n_views=1)
    a = perceive(world, cam, seed=1).points
    b = perceive(world, cam, seed=1).points
    c = perceive(world, cam, seed=1, shot=1).points
    assert np.array_equal(a, b, equal_nan=True)
    assert not np.array_equal(a, c, equal_nan=True)
