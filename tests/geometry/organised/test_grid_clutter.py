"""The clutter pass on the image grid (`afford.geometry.organised.clutter`): components of the
residual pixels, the arc test, and Algorithm 1 per component on generated organised frames."""

from __future__ import annotations

import numpy as np
import pytest
from _generated_parts import part_of
from afford.geometry.decompose import ExtractParams
from afford.geometry.organised import GridParams, extract_organised
from afford.geometry.organised.clutter import (
    _faceted,
    arc_deg,
    clutter_pass,
    facets_rms,
    residual_components,
)
from afford.geometry.primitives import Cylinder, Sphere

synthetic = pytest.importorskip("afford.geometry.synthetic")
NO_ATT = ExtractParams(attachment=False)


def test_components_split_at_a_depth_jump_and_at_a_gap():
    h, w = 10, 20
    z = np.full((h, w), 1.0)
    z[:, 10:] = 1.5  # a jump of 0.5 m between columns 9 and 10
    u, v = np.meshgrid(np.arange(w) * 0.002, np.arange(h) * 0.002)
    pts = np.stack([u, v, z], axis=-1).reshape(-1, 3)
    idx = np.arange(h * w)
    idx = idx[(idx % w) != 4]  # column 4 missing: a gap
    comp, a, b = residual_components(idx, (h, w), pts[idx], np.full(len(idx), 0.01))
    assert len(np.unique(comp)) == 3
    cols = idx % w
    for group in (cols < 4, (cols > 4) & (cols < 10), cols >= 10):
        assert len(np.unique(comp[group])) == 1
    assert len(a) == len(b) and (comp[a] == comp[b]).all()


def test_arc_of_a_half_cylinder_and_of_a_flat_strip():
    phi = np.linspace(-np.pi / 2, np.pi / 2, 400)
    z = np.linspace(0, 0.2, 400)
    pts = np.c_[0.04 * np.cos(phi), 0.04 * np.sin(phi), z]
    params = {"axis": np.array([0.0, 0.0, 1.0]), "axis_point": np.zeros(3), "radius": 0.04}
    assert arc_deg("cylinder", params, pts) >= 165
    strip = pts[np.abs(phi) < 0.2]
    assert arc_deg("cylinder", params, strip) <= 30
    ring = np.c_[0.1 * np.cos(phi), 0.1 * np.sin(phi), np.zeros(400)] + [0, 0, 1.0]
    ball = {"center": np.array([0.0, 0.0, 1.0]), "radius": 0.1}
    assert arc_deg("sphere", ball, ring) < 10  # a band: narrow across it


def _noisy(pts, sigma, seed=0):
    return pts + np.random.default_rng(seed).normal(scale=sigma, size=pts.shape)


def test_two_facets_explain_a_rounded_box_edge_not_a_mug():
    axis = {"axis": np.array([0.0, 0.0, 1.0]), "axis_point": np.zeros(3)}
    z = np.random.default_rng(3).uniform(0, 0.1, 3000)
    # a mug's side seen over 150 degrees, r 4 cm, Kinect noise at 0.8 m (sigma ~1.7 mm)
    phi = np.random.default_rng(4).uniform(-np.deg2rad(75), np.deg2rad(75), 3000)
    mug = _noisy(np.c_[0.04 * np.cos(phi), 0.04 * np.sin(phi), z], 0.0017)
    fit = dict(axis, radius=0.04)
    assert facets_rms(fit, mug) > 1.5 * np.sqrt(np.mean((np.hypot(*mug[:, :2].T) - 0.04) ** 2))
    assert not _faceted(fit, mug)
    # a box's edge: two faces 3 cm deep meeting at 90 degrees with a 5 mm round, the circle
    # that passes within the noise of it (r 2.5 cm about the corner's diagonal)
    t = np.random.default_rng(5).uniform(0, 0.03, 3000)
    side = np.random.default_rng(6).random(3000) < 0.5
    edge = np.where(side[:, None], np.c_[0.03 - t, np.zeros(3000)], np.c_[np.zeros(3000), 0.03 - t])
    box = _noisy(np.c_[edge, z], 0.0017)
    centre = np.array([0.03, 0.03, 0.0])
    r = float(np.mean(np.linalg.norm(box[:, :2] - centre[:2], axis=1)))
    fit = {"axis": np.array([0.0, 0.0, 1.0]), "axis_point": centre, "radius": r}
    assert _faceted(fit, box)


def test_clutter_pass_finds_nothing_on_too_few_pixels():
    raw = np.random.default_rng(1).normal(size=(100, 3)) + np.array([0.0, 0.0, 2.0])
    label = np.full(100, -1, dtype=np.int32)
    got = clutter_pass(raw, label, np.arange(100), (10, 10), np.zeros(3), NO_ATT, seed=0,
                       min_px=300)  # fmt: skip
    assert got == []


def test_generated_kitchen_mug_and_ball_by_components():
    synth = synthetic.make_scene("kitchen", n_views=1, seed=0)
    params = ExtractParams(attachment=False, grid_clutter=True)
    ex = extract_organised(synth.scene, params=params, grid=GridParams(residual_pass=True))
    assert ex.stats["clutter"] == "components"
    assert "thin" not in ex.timings_s
    parts = {p.id: part_of(synth, ex, p) for p in ex.primitives}
    mugs = [p for p in ex.primitives if isinstance(p, Cylinder) and parts[p.id][0] == "mug"]
    balls = [p for p in ex.primitives if isinstance(p, Sphere) and parts[p.id][0] == "ball"]
    assert mugs and abs(mugs[0].radius - 0.04) < 0.005
    assert balls and abs(balls[0].radius - 0.07) < 0.15 * 0.07
    # no curved primitive on a flat part of the kitchen
    for p in ex.primitives:
        if p.type != "plane":
            assert parts[p.id][0] in ("mug", "ball"), (p.type, parts[p.id])
    valid = synth.scene.valid
    assert (ex.labels[valid] >= 0).mean() > 0.97


def test_algorithm1_residual_still_selectable():
    synth = synthetic.make_scene("kitchen", n_views=1, seed=0)
    grid = GridParams(residual_pass=True, residual_fits="algorithm1")
    ex = extract_organised(synth.scene, params=NO_ATT, grid=grid)
    assert ex.stats["clutter"] == "algorithm1"
    with pytest.raises(ValueError, match="residual_fits"):
        GridParams(residual_fits="ransac")
