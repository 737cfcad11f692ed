"""Every selector criterion, on hand-made primitives (no extraction)."""

from __future__ import annotations

import numpy as np
import pytest
from afford.expectations import parse_expect_text
from afford.expectations._select import describe, misses, near_misses, select
from expect_helpers import UP, cylinder, expect_text, plane, room, sphere


def sel(text: str):
    ef = parse_expect_text(
        expect_text(f"  - name: a\n    select: {text}\n    must: [Support]\n"), "x"
    )
    return ef.expectations[0].select


def ids(selector, prims=None, inliers=None, up=UP):
    prims = prims if prims is not None else room()[0]
    return [p.id for p in select(selector, prims, up=up, inliers=inliers)]


def test_shape():
    assert ids(sel("{shape: sphere}")) == [6]
    assert ids(sel("{shape: cylinder}")) == [4, 5]
    assert ids(sel("{shape: plane}")) == [0, 1, 2, 3]


def test_normal_up_down_horizontal_vector_within():
    prims = [
        plane(0, normal=(0, 0, 1)),
        plane(1, normal=(0, 0, -1)),
        plane(2, normal=(0, -1, 0)),
        plane(3, normal=(0, np.sin(np.radians(12)), np.cos(np.radians(12)))),  # 12° off up
    ]
    assert ids(sel("{normal: up}"), prims) == [0, 3]  # default within 15 deg
    assert ids(sel("{normal: up, within: 10 deg}"), prims) == [0]
    assert ids(sel("{normal: down}"), prims) == [1]
    assert ids(sel("{normal: horizontal}"), prims) == [2]
    assert ids(sel("{normal: [0, -2, 0], within: 1 deg}"), prims) == [2]
    # up is the scene's: with up = -y the wall is the floor
    assert ids(sel("{normal: up}"), prims, up=np.array([0.0, -1.0, 0.0])) == [2]


def test_axis_has_no_sign():
    prims = [cylinder(0, axis=(0, 0, 1)), cylinder(1, axis=(0, 0, -1)), cylinder(2, axis=(1, 0, 0))]
    assert ids(sel("{axis: up}"), prims) == [0, 1]
    assert ids(sel("{axis: down}"), prims) == [0, 1]
    assert ids(sel("{axis: horizontal}"), prims) == [2]
    assert ids(sel("{axis: [-1, 0, 0], within: 5 deg}"), prims) == [2]


def test_normal_only_selects_planes_and_axis_only_cylinders():
    prims = room()[0]
    assert ids(sel("{normal: up}"), prims) == [0, 2]
    assert ids(sel("{axis: up}"), prims) == [4]


def test_height_band():
    assert ids(sel("{height: [0.7, 0.8]}")) == [2, 4]  # inclusive: the mug is at 0.8 m
    assert ids(sel("{shape: plane, height: [null, 0.5]}")) == [0, 3]
    assert ids(sel("{height: [70 cm, 78 cm]}")) == [2]


def test_radius_area_extent_ranges_with_units():
    assert ids(sel("{radius: [3 cm, 6 cm]}")) == [4]
    assert ids(sel("{radius: [100 mm, null]}")) == [6]
    assert ids(sel("{area: [5 m^2, null]}")) == [0, 1]
    assert ids(sel("{area: [1000 cm^2, 3000 cm^2]}")) == [3]
    # extent: largest size (plane: major extent, cylinder: max(length, diameter), sphere: diameter)
    assert ids(sel("{extent: [1 m, 1.3 m]}")) == [2, 5]
    assert ids(sel("{extent: [0.2 m, 0.25 m]}")) == [6]


def test_contains_within_tolerance_of_the_inliers():
    prims = room()[0]
    cloud = {4: np.array([[0.30, 0.30, 0.80], [0.34, 0.30, 0.80]])}
    inl = lambda pid: cloud.get(pid, np.zeros((0, 3)))  # noqa: E731
    assert ids(sel("{contains: [0.30, 0.34, 0.80]}"), prims, inl) == [4]  # 4 cm: default 5 cm
    assert ids(sel("{contains: [0.30, 0.37, 0.80]}"), prims, inl) == []  # 7 cm
    assert ids(sel("{contains: [0.30, 0.37, 0.80], tolerance: 8 cm}"), prims, inl) == [4]
    assert ids(sel("{contains: [30 cm, 37 cm, 80 cm], tolerance: 8 cm}"), prims, inl) == [4]


def test_all_criteria_must_hold():
    assert ids(sel("{shape: plane, normal: up, height: [0.7, 0.8], area: [0.5, 1]}")) == [2]
    assert ids(sel("{shape: plane, normal: up, height: [0.7, 0.8], area: [1, 2]}")) == []


def test_misses_say_what_was_measured():
    s = sel("{shape: plane, normal: up, within: 10 deg, height: [0.7, 0.8]}")
    m = misses(s, plane(0, normal=(0, -1, 0), height=0.3), up=UP, inliers=None)
    assert [x.criterion for x in m] == ["normal", "height"]
    assert "90.0 deg off up" in str(m[0]) and "0.3 m" in str(m[1])
    near = near_misses(s, room()[0], up=UP, inliers=None)
    assert near[0][0].id in (0, 1, 3)  # one failed criterion each, biggest first
    assert all(p.type == "plane" for p, _ in near)


def test_describe():
    assert describe(sphere(6, radius=0.11, height=0.11)).startswith("sphere #6 (radius 11.0 cm")
    assert "area 0.6 m^2" in describe(room()[0][2])


@pytest.mark.parametrize("bad", ["{normal: up, axis: up}", "{shape: cylinder, area: [0, 1]}",
                                 "{shape: plane, radius: [0, 1]}", "{within: 5 deg, shape: plane}",
                                 "{tolerance: 5 cm, shape: plane}", "{}"])  # fmt: skip
def test_contradictory_selectors_are_rejected(bad):
    from afford.expectations import ExpectationError

    with pytest.raises(ExpectationError) as info:
        sel(bad)
    assert info.value.line == 5
