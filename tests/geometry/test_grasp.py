"""Grasp points (Kaiser et al. 2015, Sec. II-E): on the fitted surface, on the inlier outline."""

from __future__ import annotations

import numpy as np
import pytest
from afford.geometry.grasp import grasp_points
from afford.geometry.primitives import Cylinder, Plane, Sphere
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

COMMON = {"id": 0, "n_points": 1, "rms": 0.0, "seed": 0}


def _xy_plane(area):
    """The plane z = 0, normal up, axes x and y."""
    return Plane(
        normal=(0, 0, 1),
        offset=0.0,
        centroid=(0, 0, 0),
        area=area,
        extent=(1, 1),
        axes=((1, 0, 0), (0, 1, 0)),
        **COMMON,
    )


def _frame(rng):
    R = Rotation.random(random_state=rng).as_matrix()
    return R[:, 0], R[:, 1], R[:, 2]


def _check_hand_frames(g, normals_out):
    R = Rotation.from_quat(g.orientations).as_matrix()
    np.testing.assert_allclose(R[:, :, 2], g.approaches, atol=1e-9)  # hand z = approach
    np.testing.assert_allclose(np.einsum("mi,mi->m", g.approaches, normals_out), -1, atol=1e-6)
    assert np.allclose(np.einsum("mij,mi->mj", R, normals_out)[:, 0], 0, atol=1e-6)  # x tangent


def test_plane_l_shape_outline_spacing_and_frames():
    rng = np.random.default_rng(1)
    u, v, n = _frame(rng)
    # an L: 0.8 x 0.6 m with a 0.4 x 0.3 m corner cut out (the concave corner at (0.4, 0.3))
    st = rng.uniform([0, 0], [0.8, 0.6], size=(40000, 2))
    st = st[~((st[:, 0] > 0.4) & (st[:, 1] > 0.3))]
    origin = np.array([3.0, -2.0, 1.0])
    pts = origin + st[:, :1] * u + st[:, 1:] * v + rng.normal(0, 0.002, (len(st), 1)) * n
    plane = Plane(
        normal=tuple(n),
        offset=float(-n @ origin),
        centroid=tuple(pts.mean(0)),
        area=0.36,
        extent=(0.8, 0.6),
        axes=(tuple(u), tuple(v)),
        **COMMON,
    )
    g = grasp_points(plane, pts, spacing_m=0.05)
    assert 40 <= len(g) <= 70  # perimeter 2.8 m at 5 cm
    d_plane = np.abs(g.positions @ n + plane.offset)
    assert d_plane.max() <= 0.01
    q = g.positions - origin
    s, t = q @ u, q @ v
    # on the outline: near one of the L's six edges, and inside the region (not the cut corner)
    m = 0.02  # the edges' ends, with a margin at the corners
    edge = np.min(
        np.stack(
            [
                np.abs(s),
                np.abs(t),
                np.abs(s - 0.8) + 10 * (t > 0.3 + m),
                np.abs(t - 0.6) + 10 * (s > 0.4 + m),
                np.abs(s - 0.4) + 10 * (t < 0.3 - m),
                np.abs(t - 0.3) + 10 * (s < 0.4 - m),
            ]
        ),
        axis=0,
    )
    assert edge.max() <= 0.02
    assert not np.any((s > 0.42) & (t > 0.32))
    # the inner corner is kept (a convex hull would bridge it)
    assert np.min(np.hypot(s - 0.4, t - 0.3)) <= 0.05
    dist = cKDTree(g.positions).query(g.positions, k=2)[0][:, 1]
    assert dist.min() >= 0.05 - 1e-9
    _check_hand_frames(g, np.tile(n, (len(g), 1)))
    # the hand's x points out over the edge: away from the region's interior
    inside = origin + 0.2 * u + 0.15 * v
    x = Rotation.from_quat(g.orientations).as_matrix()[:, :, 0]
    assert np.mean(np.einsum("mi,mi->m", x, g.positions - inside) > 0) > 0.9


def test_plane_shadow_inside_is_no_edge():
    rng = np.random.default_rng(2)
    st = rng.uniform(-0.5, 0.5, size=(30000, 2))
    st = st[np.hypot(st[:, 0], st[:, 1]) > 0.15]  # a hole: the shadow of a mug on the table
    pts = np.column_stack([st, np.zeros(len(st))])
    plane = _xy_plane(0.9)
    g = grasp_points(plane, pts)
    assert np.abs(g.positions[:, :2]).max(axis=1).min() >= 0.47


def test_cylinder_half_seen_rims_and_generating_lines():
    rng = np.random.default_rng(3)
    a, e1, e2 = _frame(rng)
    r, half = 0.05, 0.15
    centre = np.array([0.5, 0.2, 0.9])
    phi = rng.uniform(-np.pi / 2, np.pi / 2, 20000)
    t = rng.uniform(-half, half, 20000)
    radial = np.cos(phi)[:, None] * e1 + np.sin(phi)[:, None] * e2
    pts = centre + r * radial + t[:, None] * a + rng.normal(0, 0.001, (20000, 1)) * radial
    cyl = Cylinder(axis=tuple(a), center=tuple(centre), radius=r, length=2 * half, **COMMON)
    g = grasp_points(cyl, pts, spacing_m=0.03)
    q = g.positions - centre
    along = q @ a
    rad = q - along[:, None] * a
    assert np.abs(np.linalg.norm(rad, axis=1) - r).max() <= 0.01
    gphi = np.arctan2(rad @ e2, rad @ e1)
    on_rim = np.abs(np.abs(along) - half) <= 0.015
    on_line = np.abs(np.abs(gphi) - np.pi / 2) <= 0.015 / r
    assert np.all(on_rim | on_line)
    assert on_rim.sum() >= 4 and on_line.sum() >= 6  # both rims and both generating lines
    assert np.any(on_line & (gphi > 0)) and np.any(on_line & (gphi < 0))
    assert np.any(on_rim & (along > 0)) and np.any(on_rim & (along < 0))
    assert np.abs(gphi).max() <= np.pi / 2 + 0.015 / r  # never on the unseen back
    _check_hand_frames(g, rad / np.linalg.norm(rad, axis=1)[:, None])


def test_cylinder_seen_all_round_has_rims_only():
    rng = np.random.default_rng(4)
    phi = rng.uniform(-np.pi, np.pi, 30000)
    t = rng.uniform(-0.2, 0.2, 30000)
    pts = np.column_stack([0.04 * np.cos(phi), 0.04 * np.sin(phi), t])
    cyl = Cylinder(axis=(0, 0, 1), center=(0, 0, 0), radius=0.04, length=0.4, **COMMON)
    g = grasp_points(cyl, pts, spacing_m=0.02)
    assert len(g) >= 16
    assert np.all(np.abs(np.abs(g.positions[:, 2]) - 0.2) <= 0.015)


def test_sphere_silhouette():
    rng = np.random.default_rng(5)
    c, r = np.array([1.0, 2.0, 0.5]), 0.12
    view = np.array([1.0, 2.0, 3.0])  # looking down
    d = rng.normal(size=(30000, 3))
    d /= np.linalg.norm(d, axis=1)[:, None]
    d = d[d[:, 2] > 0]  # the visible hemisphere
    pts = c + r * d
    sph = Sphere(center=tuple(c), radius=r, **COMMON)
    g = grasp_points(sph, pts, viewpoint=view, spacing_m=0.04)
    assert len(g) >= 12
    dist = np.linalg.norm(g.positions - c, axis=1)
    assert np.abs(dist - r).max() <= 0.01
    assert np.abs(g.positions[:, 2] - c[2]).max() <= 0.03  # on the silhouette, not the top
    _check_hand_frames(g, (g.positions - c) / dist[:, None])


def test_few_points_and_bad_spacing():
    plane = _xy_plane(0.0)
    assert len(grasp_points(plane, np.zeros((2, 3)))) == 0
    assert grasp_points(plane, np.zeros((0, 3))).to_json() == []
    with pytest.raises(ValueError, match="spacing_m"):
        grasp_points(plane, np.zeros((5, 3)), spacing_m=0)


@pytest.mark.scenes
def test_recorded_table_and_mug(scene_path):
    from afford.extract import run_extract

    res = run_extract(scene_path("pcl_table_scene_mug"), seed=0)
    pts, labels = res.scene.points, res.labels
    prims = res.primitives
    table = max((p for p in prims if p.type == "plane"), key=lambda p: p.n_points)
    mugs = [p for p in prims if p.type == "cylinder" and 0.03 < p.radius < 0.05]
    assert mugs, [(p.type, getattr(p, "radius", None)) for p in prims]
    for prim in (table, mugs[0]):
        inl = pts[labels == prim.id]
        g = grasp_points(prim, inl, viewpoint=res.scene.camera_origins[0])
        assert len(g) >= 4
        if prim.type == "plane":
            d = np.abs(g.positions @ np.asarray(prim.normal) + prim.offset)
        else:
            a, c = np.asarray(prim.axis), np.asarray(prim.center)
            q = g.positions - c
            d = np.abs(np.linalg.norm(q - (q @ a)[:, None] * a, axis=1) - prim.radius)
        assert d.max() <= 0.01
        # inside the inlier outline: each grasp point has measured surface right there
        near = cKDTree(inl).query(g.positions)[0]
        assert np.percentile(near, 95) <= 0.01 + 0.01 * (prim.type == "plane")
        assert near.max() <= 0.03
    # the mug's grasp points sit on its rims and the generating lines of the seen side
    a, c = np.asarray(mugs[0].axis), np.asarray(mugs[0].center)
    g = grasp_points(mugs[0], pts[labels == mugs[0].id])
    along = (g.positions - c) @ a
    assert along.max() >= mugs[0].length / 2 - 0.015
