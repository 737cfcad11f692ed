"""Consolidation's absorb step on the two ties that float32 rounding of a bare cloud flipped
(issue 14): a pipe's top cut into step-edge strips, and a chair leg found as two stubs."""

import numpy as np
from afford.geometry.decompose import ExtractParams
from afford.geometry.decompose._fits import _Found
from afford.geometry.decompose.consolidate import _absorb


def _on_cylinder(rng, n, *, radius, centre_yz, theta_range, length, sigma):
    """``n`` noisy points on a cylinder along x (its axis through ``centre_yz``), seen over the
    angles ``theta_range`` (rad, 0 = +z)."""
    t = rng.uniform(-length / 2, length / 2, n)
    th = rng.uniform(*theta_range, n)
    r = radius + rng.normal(0.0, sigma, n)
    return np.c_[t, centre_yz[0] + r * np.sin(th), centre_yz[1] + r * np.cos(th)]


def _cylinder(radius, point, axis=(1.0, 0.0, 0.0)):
    return {"axis": np.asarray(axis), "axis_point": np.asarray(point), "radius": radius}


def test_a_strip_of_a_pipe_top_joins_the_cylinder_found_in_a_sibling_strip():
    # A horizontal pipe (r = 4 cm, 1.2 m) seen from above: RANSAC took its top for a plane,
    # `split_steps` cut that plane into strips (one layer group) and one strip was later found
    # to be the cylinder. The other strip is the pipe too and must join it.
    rng = np.random.default_rng(0)
    side = _on_cylinder(rng, 8000, radius=0.04, centre_yz=(0.0, 1.0), theta_range=(-1.4, 0.2),
                        length=1.2, sigma=0.002)  # fmt: skip
    top = _on_cylinder(rng, 2500, radius=0.04, centre_yz=(0.0, 1.0), theta_range=(0.2, 0.9),
                       length=1.2, sigma=0.002)  # fmt: skip
    raw = np.r_[side, top]
    pipe = _Found("cylinder", _cylinder(0.04, (0.0, 0.0, 1.0)), np.arange(8000), None, 0, 0, 7)
    strip = _Found("plane", {"normal": np.array([0.0, 0.0, 1.0]), "offset": -1.03},
                   np.arange(8000, len(raw)), None, 0, 0, 7)  # fmt: skip
    labels = np.r_[np.zeros(8000), np.ones(2500)].astype(np.int32)
    out = _absorb([pipe, strip], raw, labels, np.full(len(raw), 0.01), ExtractParams())
    assert np.mean(out[8000:] == 0) > 0.95


def test_sibling_strips_that_are_both_planes_stay_apart():
    # the step-edge rule itself holds for planes: a door stays apart from its carcass
    rng = np.random.default_rng(1)
    x, z = rng.uniform(0, 1, 6000), rng.uniform(0, 1, 6000)
    y = np.where(x < 0.6, 0.0, -0.006) + rng.normal(0, 0.002, 6000)
    raw = np.c_[x, y, z]
    big, small = np.flatnonzero(x < 0.6), np.flatnonzero(x >= 0.6)
    plane = {"normal": np.array([0.0, 1.0, 0.0]), "offset": 0.0}
    found = [_Found("plane", plane, big, None, 0, 0, 3),
             _Found("plane", {**plane, "offset": 0.006}, small, None, 0, 0, 3)]  # fmt: skip
    labels = np.zeros(len(raw), dtype=np.int32)
    labels[small] = 1
    out = _absorb(found, raw, labels, np.full(len(raw), 0.01), ExtractParams())
    assert (out[small] == 1).all()


def test_a_leg_found_as_two_stubs_of_which_one_has_a_wrong_radius_is_one_cylinder():
    # A vertical chair leg (r = 1.5 cm) seen from one side, returned by the thin pass as two
    # fits of the same points: one with the leg's radius, one with 4.7 cm, tangent to it on the
    # seen side (a third of a circumference does not pin a radius down). Each model explains
    # most of the other's points: the better explanation keeps both.
    rng = np.random.default_rng(2)
    leg = _on_cylinder(
        rng,
        3000,
        radius=0.015,
        centre_yz=(0.0, 0.0),
        theta_range=(-1.5, 1.5),
        length=0.4,
        sigma=0.002,
    )[:, [1, 2, 0]]  # axis along z
    order = rng.permutation(3000)
    a, b = np.sort(order[:1750]), np.sort(order[1750:])
    z = (0.0, 0.0, 1.0)
    right = _Found("cylinder", _cylinder(0.015, (0.0, 0.0, 0.0), z), a, None, -3, 0)
    wrong = _Found("cylinder", _cylinder(0.047, (0.0, -0.032, 0.0), z), b, None, -3, 0)
    labels = np.zeros(3000, dtype=np.int32)
    labels[b] = 1
    eps = np.full(3000, 0.01)
    out = _absorb([right, wrong], leg, labels, eps, ExtractParams())
    assert np.mean(out == 0) > 0.9
    assert not (out == 1).any()
