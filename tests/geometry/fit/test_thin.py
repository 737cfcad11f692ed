"""The thin-cylinder ray refit: ray offsets, its Jacobian, and radii of 1-2 cm cylinders from
depth pixels with range noise, grazing dropout, mixed pixels and a noise-selected inlier set."""

import numpy as np
import pytest
from afford.geometry.decompose import refit as extract
from afford.geometry.fit import cylinder
from afford.geometry.noise import NOISE_MODELS

SIGMA = NOISE_MODELS["kinect"].sigma
PIXEL_RAD = 1.0 / 525.0  # Kinect-like angular pixel pitch


def _depth_view(cam, *, radius, axis_point, wall_m=0.3, seed=0, flying=0.3, roll_deg=0.0):
    """One depth camera's pixels on a vertical cylinder (axis z through ``axis_point``) in front
    of a wall ``wall_m`` behind it, as the generator of the built-in scenes makes them: range
    noise σ(z) along each ray, dropout rising from 70° to 85° incidence, and mixed pixels on
    the depth edges (a pixel either side of the silhouette takes a range between the two
    sides with probability ``flying``). ``roll_deg`` turns the pixel grid about the view
    direction: at 0 its columns run along the axis, so each column's rays share one miss
    distance and the silhouette is sampled in steps of a pixel. Returns points, origins and
    a label per point (1 cylinder, 0 mixed pixel); wall points are left out (another fit
    holds them).
    """
    rng = np.random.default_rng(seed)
    cam = np.asarray(cam, dtype=float)
    c = np.asarray(axis_point, dtype=float)
    to_axis = c[:2] - cam[:2]
    dist = np.linalg.norm(to_axis)
    yaw0 = np.arctan2(to_axis[1], to_axis[0])
    pitch0 = np.arctan2(c[2] - cam[2], dist)
    half_width = np.arcsin((radius + 0.01) / dist) + 2 * PIXEL_RAD
    half_height = np.arctan2(0.3, dist)
    n_side = int(max(half_width, half_height) / PIXEL_RAD) + 1
    gu, gv = np.meshgrid(np.arange(-n_side, n_side + 1), np.arange(-n_side, n_side + 1))
    roll = np.deg2rad(roll_deg)
    du = (np.cos(roll) * gu - np.sin(roll) * gv) * PIXEL_RAD
    dv = (np.sin(roll) * gu + np.cos(roll) * gv) * PIXEL_RAD
    inside = (np.abs(du) <= half_width) & (np.abs(dv) <= half_height)
    yy = np.where(inside, yaw0 + du / np.cos(pitch0), np.nan)
    pp = np.where(inside, pitch0 + dv, np.nan)
    ray = np.stack([np.cos(pp) * np.cos(yy), np.cos(pp) * np.sin(yy), np.sin(pp)], -1)
    ray = np.nan_to_num(ray.reshape(-1, 3), nan=0.0)
    ray[~inside.reshape(-1)] = np.r_[-to_axis / dist, 0.0]  # pixels outside: away, no return
    # the ray's horizontal part meets the circle of the cross-section
    h = np.linalg.norm(ray[:, :2], axis=1)
    d2 = ray[:, :2] / h[:, None]
    w = cam[:2] - c[:2]
    b = d2 @ w
    miss = np.sqrt(np.maximum(w @ w - b * b, 0.0))
    hit = (miss < radius) & (b < 0) & inside.reshape(-1)
    t_flat = -b - np.sqrt(np.maximum(radius**2 - miss**2, 0.0))
    t = t_flat / h
    t_wall = (dist + wall_m) / (d2 @ (to_axis / dist)) / h
    true_t = np.where(hit, t, t_wall)
    surf = cam + true_t[:, None] * ray
    normal = np.c_[surf[:, :2] - c[:2], np.zeros(len(ray))] / radius
    cos_inc = np.abs(np.einsum("ij,ij->i", normal, ray))
    inc = np.degrees(np.arccos(np.clip(cos_inc, 0.0, 1.0)))
    keep = rng.random(len(ray)) < np.clip((85.0 - inc) / 15.0, 0.0, 1.0)
    # depth edges: a pixel beside one of the other side (left/right neighbour in the grid)
    grid = hit.reshape(yy.shape)
    edge = np.zeros_like(grid)
    for axis in (0, 1):  # a 4-neighbour on the other side of the silhouette
        step = np.diff(grid, axis=axis) != 0
        lo = [slice(None), slice(None)]
        hi = [slice(None), slice(None)]
        lo[axis], hi[axis] = slice(None, -1), slice(1, None)
        edge[tuple(lo)] |= step
        edge[tuple(hi)] |= step
    fly = edge.reshape(-1) & (rng.random(len(ray)) < flying)
    far_t = t_wall
    near_t = np.where(hit, t, t_wall - wall_m)  # the cylinder's depth beside the silhouette
    mix = near_t + rng.uniform(0.2, 0.8, len(ray)) * (far_t - near_t)
    rng_t = np.where(fly & hit, mix, true_t)
    rng_t = np.where(fly & ~hit, far_t - rng.uniform(0.2, 0.8, len(ray)) * wall_m, rng_t)
    rng_t = rng_t + SIGMA(rng_t) * rng.standard_normal(len(ray))
    take = ((hit & keep) | fly) & inside.reshape(-1)
    pts = cam + rng_t[take, None] * ray[take]
    label = np.where(fly[take], 0, 1)
    return pts, np.repeat(cam[None], int(take.sum()), axis=0), label


def _scene(radius, cams, *, roll_deg=0.0, wall_m=0.3, flying=0.3):
    out = [
        _depth_view(cam, radius=radius, axis_point=(0.0, 0.0, 0.5), seed=k, roll_deg=roll_deg,
                    wall_m=wall_m, flying=flying)
        for k, cam in enumerate(cams)
    ]  # fmt: skip
    return tuple(np.concatenate(parts) for parts in zip(*out, strict=True))


def _noise_selected(pts, origins, radius):
    """The inlier set a geometric fit 40 % too thin keeps: points within 3 σ of its surface."""
    thin = {
        "axis": np.array([0.0, 0, 1]),
        "axis_point": np.array([0.0, 0, 0]),
        "radius": 0.6 * radius,
    }
    rho = np.linalg.norm(pts[:, :2], axis=1)
    sigma = SIGMA(np.linalg.norm(pts - origins, axis=1))
    return thin, np.abs(rho - thin["radius"]) <= 3.0 * sigma


def test_ray_offsets_of_a_hit_and_a_miss():
    params = {"axis": np.array([0.0, 0, 1]), "axis_point": np.array([0.0, 0, 0]), "radius": 0.02}
    origins = np.array([[1.0, 0.0, 0.0], [1.0, 0.03, 0.0], [0.0, 0.0, 0.0]])
    points = np.array([[0.025, 0.0, 0.0], [0.4, 0.03, 0.0], [0.0, 0.0, 0.0]])
    points[2] = [0.0, 0.03, 0.0]  # seen from inside (the axis): the far wall, 1 cm beyond it
    miss, res = cylinder.ray_offsets(points, origins, params)
    np.testing.assert_allclose(miss, [0.0, 0.03, 0.0], atol=1e-12)
    # the hit is at range 0.98, measured 0.975; the miss is 0.4 short of its closest approach
    np.testing.assert_allclose(res, [-0.005, -0.4, 0.01], atol=1e-12)


def test_ray_jacobian_matches_finite_differences():
    pts, origins, _ = _scene(0.02, [[2.0, 0.3, 1.0]])
    sigma = SIGMA(np.linalg.norm(pts - origins, axis=1))
    start = {"axis": np.array([0.0, 0, 1]), "axis_point": np.array([0.0, 0, 0]), "radius": 0.02}
    args = cylinder._ray_setup(pts, origins, sigma, start, 400)[:7]
    fun, jac = cylinder._ray_residuals(*args), cylinder._ray_jacobian(*args)
    x = np.array([0.01, -0.02, 0.002, -0.001, 0.022])
    h = 1e-7
    numeric = np.stack([(fun(x + h * e) - fun(x - h * e)) / (2 * h) for e in np.eye(5)], axis=1)
    analytic = jac(x)
    # rows whose ray grazes the silhouette are not differentiable there: leave them out
    smooth = np.abs(analytic - numeric).max(axis=1) <= 1e-4 * np.abs(numeric).max()
    assert smooth.mean() > 0.98
    assert np.abs(analytic - numeric)[smooth].max() < 1e-4 * np.abs(numeric).max()


POST_1_VIEW = [[2.2, 0.4, 1.4]]
POST_2_VIEWS = [[1.6, -1.2, 1.2], [-0.4, 2.4, 1.0]]
HANDLE_1_VIEW = [[1.8, 0.2, 0.6]]
HANDLE_2_VIEWS = [[1.8, 0.2, 0.6], [1.2, -1.3, 0.9]]
LEG_2_VIEWS = [[0.3, 2.3, 0.9], [2.1, 0.9, 1.3]]


@pytest.mark.parametrize(
    ("radius", "cams", "roll_deg", "wall_m", "flying"),
    [
        (0.02, POST_1_VIEW, 0.0, 0.3, 0.3),  # a handrail post at 2.2 m, columns along it
        (0.02, POST_1_VIEW, 20.0, 0.3, 0.3),
        (0.02, POST_2_VIEWS, 15.0, 0.3, 0.3),
        (0.01, HANDLE_1_VIEW, 25.0, 0.05, 0.3),  # a door handle 5 cm proud of its door
        (0.01, HANDLE_2_VIEWS, 25.0, 0.05, 0.6),
        (0.015, LEG_2_VIEWS, 10.0, 0.3, 0.3),  # a chair leg
        pytest.param(
            0.01, HANDLE_1_VIEW, 0.0, 0.05, 0.3,
            marks=pytest.mark.xfail(strict=True, reason="known limit, measured -20 %: a 1 cm "
                                    "handle 6 pixels wide in one view whose columns run along "
                                    "it; its mixed pixels share the silhouette's columns"),
        ),
    ],
)  # fmt: skip
def test_thin_refit_recovers_the_radius(radius, cams, roll_deg, wall_m, flying):
    """From the inlier set of a fit 40 % too thin, whatever the pixel grid and mixed pixels.
    Measured -3.3 % to +2.6 % (the old final refit on the same points: up to +16 % on the
    handles, from their mixed pixels)."""
    pts, origins, label = _scene(radius, cams, roll_deg=roll_deg, wall_m=wall_m, flying=flying)
    start, members = _noise_selected(pts, origins, radius)
    sigma = SIGMA(np.linalg.norm(pts - origins, axis=1))
    fit, support = cylinder.refine_thin_along_rays(pts, origins, sigma, start, members=members)
    assert abs(fit["radius"] / radius - 1) < 0.05
    assert abs(fit["axis"] @ [0.0, 0, 1]) > np.cos(np.deg2rad(1.0))
    # most mixed pixels are left out of the last solve (measured: 10-31 % -> 0-5 %)
    assert 1 - label[support].mean() < 0.25 * (1 - label.mean())


def test_mixed_pixels_widen_the_plain_ray_fit_of_a_handle():
    """The failure the support selection exists for: on all the points of a 1 cm handle, its
    mixed pixels included, `refine_along_rays` reads it 15 % wide (measured +15.3 %)."""
    radius = 0.01
    pts, origins, label = _scene(radius, HANDLE_1_VIEW, roll_deg=25.0, wall_m=0.05)
    sigma = SIGMA(np.linalg.norm(pts - origins, axis=1))
    start = {"axis": np.array([0.0, 0, 1]), "axis_point": np.array([0.0, 0, 0.5]), "radius": radius}
    plain = cylinder.refine_along_rays(pts, origins, sigma, start)
    fit, _ = cylinder.refine_thin_along_rays(
        pts, origins, sigma, start, members=np.ones(len(pts), bool)
    )
    assert (label == 0).sum() > 100
    assert plain["radius"] / radius - 1 > 0.08
    assert abs(fit["radius"] / radius - 1) < 0.05


def test_too_few_points_keeps_the_start():
    start = {"axis": np.array([0.0, 0, 1]), "axis_point": np.array([0.0, 0, 0]), "radius": 0.02}
    pts = np.array([[0.02, 0.0, 0.1], [0.0, 0.02, 0.2]])
    origins = np.array([[1.0, 0, 0], [0, 1.0, 0]])
    fit, support = cylinder.refine_thin_along_rays(
        pts, origins, np.full(2, 0.005), start, members=np.ones(2, bool)
    )
    assert fit == start
    assert not support.any()


def test_members_must_name_some_point():
    start = {"axis": np.array([0.0, 0, 1]), "axis_point": np.array([0.0, 0, 0]), "radius": 0.02}
    pts = np.zeros((3, 3))
    with pytest.raises(ValueError, match="members"):
        cylinder.refine_thin_along_rays(
            pts, pts + 1.0, np.full(3, 0.005), start, members=np.zeros(3, bool)
        )


# The final refit's plausibility guard on a thin refit's axis (`extract._axis_plausible`): a turn
# onto the points' own direction is a correction, a turn away from it a runaway.


def _tilted(deg: float, azimuth_deg: float = 30.0) -> np.ndarray:
    t, a = np.deg2rad(deg), np.deg2rad(azimuth_deg)
    return np.array([np.sin(t) * np.cos(a), np.sin(t) * np.sin(a), np.cos(t)])


def test_a_leg_whose_ransac_axis_is_13_deg_off_gets_the_refit_axis():
    """The chair leg of obstacle seed 2: the start (RANSAC) axis 13° off and its radius 2.5 cm
    for 1.5 cm; the thin refit turns the axis 11-13° onto the leg. The former bare 10° guard
    threw that refit away (returned None) and kept a fit 5.6 % thin; measured here: turn 13.1°,
    axis 0.2° off, radius -2.1 %."""
    radius = 0.015
    pts, origins, label = _scene(radius, LEG_2_VIEWS, roll_deg=10.0)
    members, free = np.flatnonzero(label == 1), np.flatnonzero(label != 1)
    start = {"axis": _tilted(13.0), "axis_point": np.array([0.0, 0.0, 0.5]), "radius": 0.025}
    f = extract._Found("cylinder", dict(start), members, None, 0, 0)
    fit = extract._thin_refit(f, pts, origins, free, start, extract.ExtractParams())
    assert fit is not None
    assert abs(fit["axis"] @ [0.0, 0.0, 1.0]) > np.cos(np.deg2rad(3.0))
    assert abs(fit["radius"] / radius - 1) < 0.05


@pytest.fixture
def rod():
    """2000 points of a 1.5 cm rod 0.5 m long along z."""
    rng = np.random.default_rng(0)
    phi = rng.uniform(0, 2 * np.pi, 2000)
    return np.c_[0.015 * np.cos(phi), 0.015 * np.sin(phi), rng.uniform(0.0, 0.5, 2000)]


def test_a_turn_onto_the_points_direction_is_kept(rod):
    assert extract._axis_plausible(rod, _tilted(13.0), _tilted(1.0, 200.0))


def test_a_turn_away_from_the_points_direction_is_refused(rod):
    # 12° from the start and 20° off the rod: a runaway
    assert not extract._axis_plausible(rod, _tilted(8.0), _tilted(20.0))
    # onto a direction 6° off the rod (beyond the 5° tolerance), 23° from the start
    assert extract.THIN_REFIT_PRINCIPAL_TOL_DEG < 6.0
    assert not extract._axis_plausible(rod, _tilted(17.0, 210.0), _tilted(6.0))


def test_small_turns_pass_and_a_stub_has_no_direction_to_turn_to():
    rng = np.random.default_rng(1)
    stub = rng.normal(size=(500, 3)) * [0.015, 0.015, 0.012]  # as wide as it is long
    assert extract._axis_plausible(stub, _tilted(0.0), _tilted(8.0))
    principal, elongation = extract._principal_direction(stub)
    assert elongation < extract.THIN_REFIT_MIN_ELONGATION
    u, _ = cylinder.orthonormal(principal)
    turned = np.cos(np.deg2rad(12.0)) * principal + np.sin(np.deg2rad(12.0)) * u
    assert not extract._axis_plausible(stub, principal, turned)
