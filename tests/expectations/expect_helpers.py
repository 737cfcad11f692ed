"""Shared bits for the expectation tests: hand-made primitives and a facts builder."""

from __future__ import annotations

from pathlib import Path

import numpy as np
from afford.engine import evaluate, load_rules
from afford.expectations._check import SceneFacts
from afford.geometry.primitives import Cylinder, Plane, Sphere

REPO = Path(__file__).resolve().parents[2]
RULES = REPO / "rules" / "whole_body.aff"  # our rules, the default
UP = np.array([0.0, 0.0, 1.0])


def plane(pid, *, normal=(0, 0, 1), area=1.0, extent=(1.0, 1.0), height=0.0, **kw):
    axes = ((1, 0, 0), (0, 1, 0)) if abs(normal[2]) > 0.9 else ((0, 1, 0), (0, 0, 1))
    if abs(normal[2]) < 0.9 and abs(normal[1]) > 0.9:
        axes = ((1, 0, 0), (0, 0, 1))
    return Plane(
        id=pid, n_points=kw.pop("n_points", 1000), rms=0.001, seed=0, normal=normal, offset=0.0,
        centroid=kw.pop("centroid", (0, 0, height)), area=area, extent=extent, axes=axes,
        height=height, **kw,
    )  # fmt: skip


def cylinder(pid, *, axis=(0, 0, 1), radius=0.03, length=0.5, height=1.0, **kw):
    return Cylinder(
        id=pid, n_points=kw.pop("n_points", 500), rms=0.001, seed=0, axis=axis,
        center=kw.pop("center", (0, 0, height)), radius=radius, length=length, height=height,
        **kw,
    )  # fmt: skip


def sphere(pid, *, radius=0.1, height=0.1, **kw):
    return Sphere(
        id=pid, n_points=kw.pop("n_points", 300), rms=0.001, seed=0,
        center=kw.pop("center", (0, 0, height)), radius=radius, height=height, **kw,
    )  # fmt: skip


def room():
    """Floor, wall, table top, box front, mug, rail, ball; inliers: a cube of points each."""
    prims = [
        plane(0, normal=(0, 0, 1), area=12.0, extent=(4, 3), height=0.0),
        plane(1, normal=(0, -1, 0), area=10.0, extent=(4, 2.5), height=1.25),
        plane(2, normal=(0, 0, 1), area=0.6, extent=(1.0, 0.6), height=0.75),
        plane(3, normal=(0, -1, 0), area=0.2, extent=(0.5, 0.4), height=0.2),
        cylinder(4, axis=(0, 0, 1), radius=0.04, length=0.1, height=0.8, center=(0.3, 0.3, 0.8)),
        cylinder(5, axis=(1, 0, 0), radius=0.02, length=1.2, height=1.0),
        sphere(6, radius=0.11, height=0.11, center=(1.0, 1.0, 0.11)),
    ]
    centres = {p.id: np.asarray(getattr(p, "centroid", None) or p.center) for p in prims}
    return prims, centres


def facts(prims=None, centres=None, ruleset=None, up=UP):
    if prims is None:
        prims, centres = room()
    rs = ruleset or load_rules(RULES)
    rng = np.random.default_rng(0)
    cloud = {pid: c + rng.uniform(-0.02, 0.02, (50, 3)) for pid, c in (centres or {}).items()}
    return SceneFacts(
        prims, up, evaluate(rs, prims, up=up), rs,
        inliers=lambda pid: cloud.get(pid, np.zeros((0, 3))),
    )  # fmt: skip


def expect_text(items: str, scene: str = "generated:obstacle") -> str:
    return f"schema: afford.expect/1\nscene: {scene}\nexpect:\n{items}"
