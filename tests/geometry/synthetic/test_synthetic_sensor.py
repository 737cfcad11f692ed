"""The simulated Kinect: noise model, quantisation, dropout, shapes, camera poses."""

from __future__ import annotations

import numpy as np
import pytest
from afford.geometry.synthetic import KINECT, intrinsics, look_at
from afford.geometry.synthetic._shapes import make_ball, make_rect, make_tube


def test_axial_sigma_matches_the_lessons_note():
    assert KINECT.axial_sigma_m(0.4) == pytest.approx(0.0012)
    assert KINECT.axial_sigma_m(2.4) == pytest.approx(0.0012 + 0.0019 * 4.0)


def test_depth_steps_are_z_squared_over_315():
    assert KINECT.depth_step_m(2.0) == pytest.approx(4.0 / 315.0)
    z = np.linspace(0.5, 3.9, 200_000)  # denser than the 0.8 mm steps at 0.5 m
    levels = np.unique(KINECT.quantise(z))
    gaps = np.diff(levels)
    mid = levels[:-1]
    assert np.allclose(gaps, mid**2 / 315.0, rtol=0.05)
    assert np.abs(KINECT.quantise(z) - z).max() <= KINECT.depth_step_m(3.95).max() / 2 + 1e-12


def test_dropout_probability_ramp():
    ang = np.radians([0.0, 60.0, 70.0, 77.5, 85.0, 89.0])
    keep = KINECT.keep_probability(np.cos(ang))
    assert keep == pytest.approx([1.0, 1.0, 1.0, 0.5, 0.0, 0.0])


def test_intrinsics_scale_with_width():
    k = intrinsics(640, 480)
    assert k[0, 0] == k[1, 1] == 525.0 and (k[0, 2], k[1, 2]) == (319.5, 239.5)
    assert intrinsics(320, 240)[0, 0] == pytest.approx(262.5)


def test_look_at_is_an_optical_frame():
    t = look_at([0.0, -2.0, 1.5], [0.0, 0.0, 0.5])
    r = t[:3, :3]
    assert np.allclose(r.T @ r, np.eye(3)) and np.isclose(np.linalg.det(r), 1.0)
    assert np.allclose(r[:, 0], [1.0, 0.0, 0.0])  # x right
    assert r[2, 1] < 0  # y down
    fwd = np.array([0.0, 2.0, -1.0]) / np.sqrt(5.0)
    assert np.allclose(r[:, 2], fwd)


def _rays(dirs):
    return np.ascontiguousarray(np.asarray(dirs, dtype=np.float64).T)


def test_rect_hits_inside_only_from_both_sides():
    rect = make_rect([0, 0, 0], [0, 0, 1], [1, 0, 0], 2.0, 1.0)
    t = rect.intersect(
        np.array([0.0, 0.0, 2.0]), _rays([[0, 0, -1], [0.9 / 2, 0, -1], [1.1 / 2, 0, -1]])
    )
    assert t == pytest.approx([2.0, 2.0, np.inf])
    t = rect.intersect(np.array([0.0, 0.4, -1.0]), _rays([[0, 0, 1], [0, 0, -1]]))
    assert t == pytest.approx([1.0, np.inf])


def test_tube_outside_inside_and_clip():
    tube = make_tube([0, 0, 0], [0, 0, 1], 0.5)
    t = tube.intersect(np.array([2.0, 0.0, 0.5]), _rays([[-1, 0, 0], [-1, 0, 1]]))
    assert t == pytest.approx([1.5, np.inf])  # the second ray passes above the open top
    # from inside the axis, the wall is hit at the radius
    assert tube.intersect(np.array([0.0, 0.0, 0.5]), _rays([[0, 1, 0]])) == pytest.approx([0.5])
    half = make_tube([0, -5, 0], [0, 5, 0], 1.0, clips=(([0, 0, 1], 0.0),))
    t = half.intersect(np.array([0.0, 0.0, 0.1]), _rays([[0, 0, 1], [0, 0, -1]]))
    assert t == pytest.approx([0.9, np.inf])  # lower half clipped away
    n = tube.normals_at(np.array([[0.5, 0.0, 0.3]]))
    assert n == pytest.approx(np.array([[1.0, 0.0, 0.0]]))


def test_ball_first_hit():
    ball = make_ball([0, 0, 0], 1.0)
    t = ball.intersect(np.array([0.0, 0.0, -3.0]), _rays([[0, 0, 1], [0, 1, 0]]))
    assert t == pytest.approx([2.0, np.inf])
