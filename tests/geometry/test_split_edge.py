"""A cylinder wrapped round the edge of two planes is split back into them; a pipe is not."""

import numpy as np
from afford.geometry.decompose._fits import _Found
from afford.geometry.decompose.edge import split_edge


def _cylinder_fit(points, radius, axis_point):
    params = {"axis": np.array([1.0, 0.0, 0.0]), "axis_point": np.asarray(axis_point, float),
              "radius": radius}  # fmt: skip
    return _Found("cylinder", params, np.arange(len(points)), None, 0, 0)


def test_a_stair_nosing_taken_for_a_cylinder_is_two_planes():
    # the generated staircase, bare (seeds 2-3): a 7-10 cm cylinder round the edge of a
    # riser (y = 0, below) and its tread (z = 0, behind), thresholds 3-5 cm
    rng = np.random.default_rng(0)
    n = 3000
    tread = np.column_stack([rng.uniform(0, 1, n), rng.uniform(0, 0.2, n), np.zeros(n)])
    riser = np.column_stack([rng.uniform(0, 1, n), np.zeros(n), rng.uniform(-0.2, 0, n)])
    pts = np.vstack([tread, riser])
    pts[:n, 2] += rng.normal(0, 0.008, n)
    pts[n:, 1] += rng.normal(0, 0.008, n)
    f = _cylinder_fit(pts, 0.08, [0.5, 0.08, -0.08])
    faces = split_edge(f, pts, np.full(len(pts), 0.04), min_radius_m=0.06)
    assert [p.shape for p in faces] == ["plane", "plane"]
    normals = sorted(np.abs(p.params["normal"]).argmax() for p in faces)
    assert normals == [1, 2]  # one face normal to y (the riser), one to z (the tread)
    for p in faces:  # each face holds its own points (the tread's are the first n)
        is_tread = np.abs(p.params["normal"]).argmax() == 2
        assert np.mean((p.raw < n) == is_tread) > 0.9


def test_a_half_seen_pipe_stays_a_cylinder():
    rng = np.random.default_rng(1)
    n = 6000
    phi = rng.uniform(-np.pi / 2, np.pi / 2, n)  # the half facing the sensors
    r = 0.08 + rng.normal(0, 0.008, n)
    pts = np.column_stack([rng.uniform(0, 1, n), r * np.sin(phi), -r * np.cos(phi)])
    f = _cylinder_fit(pts, 0.08, [0.5, 0.0, 0.0])
    assert split_edge(f, pts, np.full(n, 0.04), min_radius_m=0.06) == [f]


def test_a_thin_cylinder_is_left_to_the_thin_tests():
    rng = np.random.default_rng(2)
    n = 2000
    phi = rng.uniform(-np.pi / 2, np.pi / 2, n)
    r = 0.02 + rng.normal(0, 0.008, n)
    pts = np.column_stack([rng.uniform(0, 1, n), r * np.sin(phi), -r * np.cos(phi)])
    f = _cylinder_fit(pts, 0.02, [0.5, 0.0, 0.0])
    assert split_edge(f, pts, np.full(n, 0.03), min_radius_m=0.06) == [f]
