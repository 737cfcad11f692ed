"""Final refits: robust plane TLS, and the cylinder fit under depth noise along sensor rays."""

import numpy as np
import pytest
from afford.geometry.fit import cylinder, plane


def _rail_seen_by(cams, *, radius=0.02, sigma=0.006, n_per_view=1500, seed=0):
    """Points on a horizontal rail (axis x, through (0, 0, 1)) as depth cameras at ``cams`` see
    it: each ray meets the surface, then the range gets Gaussian noise along the ray."""
    rng = np.random.default_rng(seed)
    pts, origins = [], []
    for cam in np.asarray(cams, float):
        # visible half: surface normals facing the camera (in the y-z cross-section)
        to_cam = cam[1:] - np.array([0.0, 1.0])
        mid = np.arctan2(to_cam[1], to_cam[0])
        ang = mid + rng.uniform(-np.pi / 2 * 0.95, np.pi / 2 * 0.95, n_per_view)
        x = rng.uniform(-0.5, 0.5, n_per_view)
        surf = np.c_[x, radius * np.cos(ang), 1.0 + radius * np.sin(ang)]
        ray = surf - cam
        rng_m = np.linalg.norm(ray, axis=1)
        ray /= rng_m[:, None]
        pts.append(cam + ray * (rng_m + rng.normal(0.0, sigma, n_per_view))[:, None])
        origins.append(np.repeat(cam[None], n_per_view, axis=0))
    return np.concatenate(pts), np.concatenate(origins)


def test_ray_fit_removes_the_radius_bias_of_a_geometric_fit():
    cams = [[0.3, -1.8, 1.2]]
    pts, origins = _rail_seen_by(cams, sigma=0.01)
    start = {"axis": np.array([1.0, 0, 0]), "axis_point": np.array([0.0, 0, 1.0]), "radius": 0.02}
    geo = cylinder.refine(pts, np.zeros_like(pts), start)
    sigma = np.full(len(pts), 0.01)
    ray = cylinder.refine_along_rays(pts, origins, sigma, geo)
    assert geo["radius"] / 0.02 - 1 < -0.06  # the bias the ray fit exists for (-7.7 %)
    assert abs(ray["radius"] / 0.02 - 1) < 0.04  # measured -2.4 %
    assert abs(abs(ray["axis"] @ [1.0, 0, 0]) - 1) < 1e-3


def test_ray_fit_of_a_tunnel_seen_from_inside():
    rng = np.random.default_rng(1)
    cam = np.array([0.2, 0.0, 0.9])
    ang = rng.uniform(0.2, np.pi - 0.2, 4000)
    y = rng.uniform(0.5, 4.0, 4000)
    surf = np.c_[1.8 * np.cos(ang), y, 1.8 * np.sin(ang)]  # axis along y through the origin
    ray = surf - cam
    r = np.linalg.norm(ray, axis=1)
    ray /= r[:, None]
    pts = cam + ray * (r + rng.normal(0, 0.01, len(r)))[:, None]
    start = {"axis": np.array([0.0, 1, 0]), "axis_point": np.zeros(3), "radius": 1.7}
    fit = cylinder.refine_along_rays(
        pts, np.repeat(cam[None], len(pts), 0), np.full(len(pts), 0.01), start
    )
    assert abs(fit["radius"] - 1.8) < 0.01


def test_ray_fit_ignores_points_of_a_post_under_the_rail():
    pts, origins = _rail_seen_by([[0.3, -1.8, 1.2], [-0.8, -1.5, 1.5]], radius=0.045, sigma=0.008)
    rng = np.random.default_rng(2)
    post = np.c_[
        rng.normal(0.2, 0.01, 300), rng.normal(-0.02, 0.005, 300), rng.uniform(0.9, 0.955, 300)
    ]
    allp = np.concatenate([pts, post])
    allo = np.concatenate([origins, np.repeat([[0.3, -1.8, 1.2]], 300, 0)])
    start = {"axis": np.array([1.0, 0, 0]), "axis_point": np.array([0.0, 0, 1.0]), "radius": 0.043}
    fit = cylinder.refine_along_rays(allp, allo, np.full(len(allp), 0.008), start)
    assert abs(fit["radius"] / 0.045 - 1) < 0.04


@pytest.mark.parametrize("fraction", [0.0, 0.1])
def test_robust_plane_is_not_tilted_by_a_rim_of_other_points(fraction):
    rng = np.random.default_rng(3)
    n = 20000
    xy = rng.uniform(-0.5, 0.5, (n, 2))
    pts = np.c_[xy, rng.normal(0, 0.003, n)]
    k = int(fraction * n)
    pts[:k, 2] = 0.02 + 0.1 * (pts[:k, 0] + 0.5)  # a sloping rim along one edge
    pts[:k, 0] = rng.uniform(0.45, 0.5, k)
    fit = plane.refine_robust(pts, {"normal": np.array([0.0, 0, 1]), "offset": 0.0})
    assert np.degrees(np.arccos(abs(fit["normal"][2]))) < 0.3
