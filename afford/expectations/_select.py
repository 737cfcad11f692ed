"""Selectors: which primitives of an extracted scene an expectation is about.

Primitives are selected by geometry, never by id (ids change between runs). Each criterion of a
:class:`~afford.expectations._schema.Selector` is tested on its own, so a selector that matches
nothing can say which criterion each near miss failed, with the measured value.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import numpy.typing as npt

from ._schema import Direction, Range, Selector

__all__ = ["Miss", "describe", "near_misses", "select"]

Inliers = Callable[[int], np.ndarray]
"""``inliers(primitive_id)`` -> (M, 3) inlier points of that primitive."""


@dataclass(frozen=True)
class Miss:
    """A criterion a primitive failed: ``criterion``, what was measured, what was asked."""

    criterion: str
    measured: str
    wanted: str

    def __str__(self) -> str:
        return f"{self.criterion} {self.measured} (wanted {self.wanted})"


def _shape(p: Any) -> str:
    return str(p.type)


def _angle_deg(u: np.ndarray, v: np.ndarray) -> float:
    c = float(np.dot(u, v) / (np.linalg.norm(u) * np.linalg.norm(v)))
    return math.degrees(math.acos(max(-1.0, min(1.0, c))))


def _direction_miss(
    name: str, vec: Sequence[float], d: Direction, up: np.ndarray, undirected: bool
) -> Miss | None:
    v = np.asarray(vec, dtype=float)
    tol = math.degrees(d.within_rad)
    if d.kind == "horizontal":
        dev = abs(_angle_deg(v, up) - 90.0)
        target = "horizontal"
    else:
        ref = {"up": up, "down": -up}.get(d.kind)
        ref = np.asarray(d.vector, dtype=float) if ref is None else ref
        dev = _angle_deg(v, ref)
        if undirected:  # a cylinder's axis has no sign
            dev = min(dev, 180.0 - dev)
        target = d.kind if d.vector is None else "[" + ", ".join(f"{x:.2f}" for x in ref) + "]"
    if dev <= tol + 1e-9:
        return None
    return Miss(name, f"{dev:.1f} deg off {target}", f"within {tol:g} deg")


def _extent(p: Any) -> float:
    shape = _shape(p)
    if shape == "plane":
        return float(max(p.extent))
    if shape == "cylinder":
        return float(max(p.length, 2.0 * p.radius))
    return float(2.0 * p.radius)


def _range_miss(name: str, value: float, r: Range, unit: str) -> Miss | None:
    if value in r:
        return None
    lo = "-inf" if r.lo is None else f"{r.lo:.3g}"
    hi = "inf" if r.hi is None else f"{r.hi:.3g}"
    return Miss(name, f"{value:.3g} {unit}", f"[{lo}, {hi}] {unit}")


def misses(sel: Selector, p: Any, *, up: np.ndarray, inliers: Inliers | None) -> list[Miss]:
    """Every criterion of ``sel`` that primitive ``p`` fails (empty: it is selected)."""
    shape = _shape(p)
    out: list[Miss] = []

    def add(m: Miss | None) -> None:
        if m is not None:
            out.append(m)

    if sel.shape is not None and shape != sel.shape:
        return [Miss("shape", shape, sel.shape)]
    if sel.normal is not None:
        if shape != "plane":
            return [Miss("shape", shape, "plane (for normal)")]
        add(_direction_miss("normal", p.normal, sel.normal, up, undirected=False))
    if sel.axis is not None:
        if shape != "cylinder":
            return [Miss("shape", shape, "cylinder (for axis)")]
        add(_direction_miss("axis", p.axis, sel.axis, up, undirected=True))
    if sel.area is not None:
        if shape != "plane":
            return [Miss("shape", shape, "plane (for area)")]
        add(_range_miss("area", float(p.area), sel.area, "m^2"))
    if sel.radius is not None:
        if shape == "plane":
            return [Miss("shape", shape, "cylinder or sphere (for radius)")]
        add(_range_miss("radius", float(p.radius), sel.radius, "m"))
    if sel.height is not None:
        add(_range_miss("height", float(p.height), sel.height, "m"))
    if sel.extent is not None:
        add(_range_miss("extent", _extent(p), sel.extent, "m"))
    if sel.contains is not None and not out:  # the costly test last, only when still in
        pts = inliers(p.id) if inliers is not None else np.zeros((0, 3))
        if len(pts) == 0:
            out.append(Miss("contains", "no inlier points", f"within {sel.tolerance_m:g} m"))
        else:
            d2 = np.sum((pts - np.asarray(sel.contains, dtype=pts.dtype)) ** 2, axis=1)
            dist = math.sqrt(float(d2.min()))
            if dist > sel.tolerance_m:
                out.append(
                    Miss(
                        "contains", f"nearest inlier {dist:.3f} m away", f"<= {sel.tolerance_m:g} m"
                    )
                )
    return out


def select(
    sel: Selector, primitives: Sequence[Any], *, up: npt.ArrayLike, inliers: Inliers | None
) -> list[Any]:
    """The primitives that meet every criterion of ``sel``, in id order."""
    u = np.asarray(up, dtype=float)
    u = u / np.linalg.norm(u)
    return [p for p in primitives if not misses(sel, p, up=u, inliers=inliers)]


def near_misses(
    sel: Selector,
    primitives: Sequence[Any],
    *,
    up: npt.ArrayLike,
    inliers: Inliers | None,
    n: int = 3,
) -> list[tuple[Any, list[Miss]]]:
    """Up to ``n`` primitives of the right shape that fail the fewest criteria, with the misses."""
    u = np.asarray(up, dtype=float)
    u = u / np.linalg.norm(u)
    scored = []
    for p in primitives:
        m = misses(sel, p, up=u, inliers=inliers)
        if m and m[0].criterion != "shape":
            scored.append((len(m), -int(p.n_points), p.id, p, m))
    scored.sort(key=lambda t: t[:3])
    return [(p, m) for *_, p, m in scored[:n]]


def describe(p: Any) -> str:
    """``plane #3 (normal +0.00 +0.00 +1.00, area 0.81 m^2, height 0.74 m, 12034 points)``."""
    shape = _shape(p)
    vec = lambda v: " ".join(f"{float(x):+.2f}" for x in v)  # noqa: E731
    if shape == "plane":
        what = f"normal {vec(p.normal)}, area {p.area:.3g} m^2, extent {p.extent[0]:.2f} x "
        what += f"{p.extent[1]:.2f} m"
    elif shape == "cylinder":
        what = f"axis {vec(p.axis)}, radius {100 * p.radius:.1f} cm, length {p.length:.2f} m"
    else:
        what = f"radius {100 * p.radius:.1f} cm"
    return f"{shape} #{p.id} ({what}, height {p.height:.2f} m, {p.n_points} points)"
