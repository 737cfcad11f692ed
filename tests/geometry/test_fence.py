"""A plane fit made of sticks (a rail on its posts) is split back into the sticks."""

import numpy as np
from afford.geometry.decompose import ExtractParams
from afford.geometry.decompose._fits import _Found
from afford.geometry.decompose.fence import _refit_line, line_bands, split_fence


def _stick(rng, a, b, n, r=0.02, sigma=0.006):
    """Front half of a tube of radius ``r`` from ``a`` to ``b`` (in the plane x = 0), seen from
    -x, with range noise ``sigma`` along x."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    t = rng.uniform(0, 1, n)
    phi = rng.uniform(-np.pi / 2, np.pi / 2, n)
    axis = (b - a) / np.linalg.norm(b - a)
    side = np.cross([1.0, 0.0, 0.0], axis)
    pts = a + np.outer(t, b - a) + np.outer(r * np.sin(phi), side)
    pts[:, 0] += -r * np.cos(phi) + rng.normal(0, sigma, n)
    return pts


def _as_plane(pts):
    return _Found("plane", {"normal": np.array([-1.0, 0.0, 0.0]), "offset": 0.0},
                  np.arange(len(pts)), None, 0, 0)  # fmt: skip


def _stick_test(piece):
    piece.shape = "cylinder"  # stands in for the strip-to-stick conversion
    return True


def test_a_rail_on_two_posts_comes_back_as_three_bands():
    rng = np.random.default_rng(0)
    rail = _stick(rng, [0, 0, 1.0], [0, 3.0, 1.0], 3000)
    posts = [_stick(rng, [0, y, 0.0], [0, y, 0.98], 1000) for y in (0.5, 2.0)]
    pts = np.vstack([rail, *posts])
    sticks = split_fence(_as_plane(pts), pts, ExtractParams(), _stick_test)
    assert len(sticks) == 3
    assert all(s.shape == "cylinder" for s in sticks)
    sizes = sorted(len(s.raw) for s in sticks)
    assert sizes[-1] > 2500 and sizes[0] > 800  # the rail, then each post


def test_a_filled_plane_is_no_fence():
    rng = np.random.default_rng(1)
    pts = np.column_stack([rng.normal(0, 0.01, 8000), rng.uniform(0, 0.6, (8000, 2))])
    assert line_bands(pts[:, 1:], 0.06) == []
    f = _as_plane(pts)
    assert split_fence(f, pts, ExtractParams(), _stick_test) == [f]


def test_a_fence_whose_bands_are_not_sticks_stays_a_plane():
    rng = np.random.default_rng(2)
    rail = _stick(rng, [0, 0, 1.0], [0, 3.0, 1.0], 3000)
    post = _stick(rng, [0, 1.0, 0.0], [0, 1.0, 0.98], 1000)
    pts = np.vstack([rail, post])
    f = _as_plane(pts)
    assert split_fence(f, pts, ExtractParams(), lambda piece: False) == [f]


def test_a_sparse_scrap_beside_one_stick_is_no_fence():
    # a strip along the top of a pipe (one dense stick) and, across it, the scrap of stray
    # points its first band leaves: 130 points over 0.3 m against 1000 over 0.3 m. Taken as
    # a second stick it would become a false thin cylinder across the pipe (the 1.5 M bare
    # obstacle cloud); a fence's posts are about as dense as its rail
    rng = np.random.default_rng(3)
    strip = _stick(rng, [0, 0, 1.0], [0, 0.3, 1.0], 1000)
    scrap = _stick(rng, [0, 0.05, 1.08], [0, 0.25, 1.3], 130, r=0.005)
    pts = np.vstack([strip, scrap])
    uv = pts[:, 1:]
    bands = line_bands(uv, ExtractParams().thin_max_radius_m)
    assert len(bands) == 1 and len(bands[0]) > 900
    f = _as_plane(pts)
    assert split_fence(f, pts, ExtractParams(), _stick_test) == [f]


def test_a_rail_with_the_stub_of_a_post_below_it_is_split():
    # the generated tunnel, bare, float32 (seed 2): the coarse pass explains the handrail and
    # the top 18 cm of a post by one plane; the rail's band takes the post's top 6 cm, and the
    # 12 cm left are too short for a line of their own. Kept whole, the plane stayed a false
    # positive and the rail was missed
    rng = np.random.default_rng(4)
    rail = _stick(rng, [0, 0, 1.0], [0, 0.7, 1.0], 2000)
    post = _stick(rng, [0, 0.5, 0.82], [0, 0.5, 1.0], 500)
    pts = np.vstack([rail, post])
    pieces = split_fence(_as_plane(pts), pts, ExtractParams(), _stick_test)
    assert len(pieces) == 2
    rail_piece = max(pieces, key=lambda p: len(p.raw))
    assert rail_piece.shape == "cylinder" and np.isin(np.arange(2000), rail_piece.raw).mean() > 0.98
    stub = min(pieces, key=lambda p: len(p.raw))
    assert len(stub.raw) > 150 and (stub.raw >= 2000).all()  # the post's points only


def test_a_band_s_line_is_refitted_along_its_stick():
    # the line through two sampled points of a 0.7 m rail is a few degrees off it, which smears
    # the rail across its band: refitted to the band's points it lies along the rail
    rng = np.random.default_rng(5)
    uv = np.column_stack([rng.uniform(0, 0.7, 2000), rng.normal(0, 0.01, 2000)])
    tilt = np.deg2rad(5.7)
    start, direction = _refit_line(
        uv, np.array([0.0, -0.02]), np.array([np.cos(tilt), np.sin(tilt)]), 0.06
    )
    assert abs(direction[1]) < np.sin(np.deg2rad(0.5))
    assert abs(start[1]) < 0.002
