"""Shared bits for the engine tests (imported by name: the test folder is on sys.path)."""

from __future__ import annotations

from pathlib import Path

from afford.geometry.primitives import Cylinder, Plane, Sphere

REPO = Path(__file__).resolve().parents[2]
RULES = REPO / "rules"

PRELUDE = """class Affordance
class Stabilization is Affordance { validated_by = "1a, 2a" }
class Manipulation is Affordance { validated_by = "1b, 2b, 3" }
robot r { hand_span = 12 cm  arm_reach = 75 cm  max_push = 80 N  urdf = "x" }
"""
PRELUDE_LINES = PRELUDE.count("\n")


def plane(
    pid=0,
    *,
    normal=(0, 0, 1),
    area=1.0,
    extent=(1.0, 1.0),
    axes=None,
    height=0.0,
    centroid=(0, 0, 0),
):
    if axes is None:
        axes = ((1, 0, 0), (0, 1, 0)) if abs(normal[2]) > 0.9 else ((0, 1, 0), (0, 0, 1))
    return Plane(
        id=pid,
        n_points=100,
        rms=0.001,
        seed=0,
        normal=normal,
        offset=0.0,
        centroid=centroid,
        area=area,
        extent=extent,
        axes=axes,
        height=height,
    )


def cylinder(pid=0, *, axis=(0, 0, 1), radius=0.03, length=0.5, height=1.0, center=(0, 0, 1)):
    return Cylinder(
        id=pid,
        n_points=100,
        rms=0.001,
        seed=0,
        axis=axis,
        center=center,
        radius=radius,
        length=length,
        height=height,
    )


def sphere(pid=0, *, radius=0.1, height=0.1, center=(0, 0, 0.1)):
    return Sphere(
        id=pid, n_points=100, rms=0.001, seed=0, center=center, radius=radius, height=height
    )
