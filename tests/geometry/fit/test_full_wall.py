"""The full-wall refit of a cylinder whose inliers hold only an arc of an oval pipe."""

import numpy as np
from afford.geometry.fit import cylinder as cylinder_fit
from afford.geometry.fit.full_wall import refit_full_wall


def _pipe(rng, a_m, b_m, n, sigma=0.0005, arc=(-np.pi, np.pi)):
    """Points on an elliptic pipe along z (semi-axes ``a_m`` along x, ``b_m`` along y)."""
    phi = rng.uniform(*arc, n)
    z = rng.uniform(-0.3, 0.0, n)
    return np.column_stack([a_m * np.cos(phi), b_m * np.sin(phi), z]) + rng.normal(0, sigma, (n, 3))


def _arc_fit(pts):
    start = {"axis": np.array([0.0, 0.0, 1.0]), "axis_point": np.zeros(3), "radius": 0.09}
    return cylinder_fit.refine(pts, np.zeros_like(pts), start, max_points=5000)


def test_an_oval_pipe_is_refitted_on_its_full_wall():
    # the 180 mm lab pipe's section: semi-axes 89.9 / 83.4 mm. The arc around the long axis,
    # dense (the far wall, 114° around the end of the short axis), is the arc RANSAC keeps;
    # the rest of the wall is left unlabelled.
    rng = np.random.default_rng(0)
    top = np.pi / 2
    far = _pipe(rng, 0.0899, 0.0834, 20000, arc=(top - 1.0, top + 1.0))
    rest = _pipe(rng, 0.0899, 0.0834, 12000, arc=(top + 1.0, top + 2 * np.pi - 1.0))
    arc = _arc_fit(far)
    assert arc["radius"] > 0.092  # the curvature there: up to a² / b = 96.9 mm
    wall = refit_full_wall(far, rest, arc)
    assert wall is not None
    full = _arc_fit(np.vstack([far, rest]))["radius"]  # every point of the wall
    assert abs(wall["radius"] / full - 1) < 0.02
    assert 0.0834 < wall["radius"] < 0.0899


def test_a_round_pipe_keeps_its_fit():
    rng = np.random.default_rng(1)
    far = _pipe(rng, 0.09, 0.09, 20000, arc=(-1.0, 1.0))
    rest = _pipe(rng, 0.09, 0.09, 12000, arc=(1.0, 2 * np.pi - 1.0))
    clutter = rng.uniform(-0.2, 0.2, (3000, 3))
    arc = _arc_fit(far)
    assert abs(arc["radius"] - 0.09) < 0.002
    wall = refit_full_wall(far, np.vstack([rest, clutter]), arc)
    # the round wall's circle is the arc's: no fuller wall, or the same radius
    assert wall is None or abs(wall["radius"] - 0.09) < 0.001


def test_noise_wider_than_the_band_leaves_the_fit_alone():
    rng = np.random.default_rng(2)
    far = _pipe(rng, 0.05, 0.05, 5000, sigma=0.008, arc=(-1.0, 1.0))
    free = rng.uniform(-0.1, 0.1, (2000, 3))
    arc = _arc_fit(far)
    assert refit_full_wall(far, free, arc) is None


def test_band_test_is_the_hypot_test_to_the_bit():
    """`_in_band` decides as ``|hypot(dx, dy) - r| <= band`` everywhere, on random circles
    and on points placed on the band's edges (where only libm's hypot can decide)."""
    from afford.geometry.fit.full_wall import _in_band

    rng = np.random.default_rng(5)
    for _ in range(40):
        sub = rng.normal(size=(2000, 2)) * rng.uniform(0.01, 3)
        centre, radius = rng.normal(size=(20, 2)) * 0.1, rng.uniform(0.01, 3, (20, 1))
        band = float(rng.uniform(1e-4, 0.05))
        dx, dy = sub[None, :, 0] - centre[:, 0:1], sub[None, :, 1] - centre[:, 1:2]
        ref = np.abs(np.hypot(dx, dy) - radius) <= band
        assert np.array_equal(_in_band(dx, dy, radius, band), ref)
    for band in (0.3, 0.1, 0.05, 0.02):
        ring = rng.normal(size=(3000, 2))
        ring /= np.linalg.norm(ring, axis=1, keepdims=True)
        for r_edge in (0.7 + band, 0.7 - band):
            dx, dy = (ring * r_edge)[None, :, 0], (ring * r_edge)[None, :, 1]
            ref = np.abs(np.hypot(dx, dy) - 0.7) <= band
            assert 0 < ref.sum() < ref.size  # rounding puts some just inside, some outside
            assert np.array_equal(_in_band(dx, dy, np.full((1, 1), 0.7), band), ref)
