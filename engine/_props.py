"""The language's vocabulary: primitive properties (unit, shapes that have them, meaning),
directions, functions and Table I's validation strategies."""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

from ._units import AREA, DIMENSIONLESS, FORCE, LENGTH, Dim

SHAPES = ("plane", "cylinder", "sphere")
ALL = frozenset(SHAPES)


@dataclass(frozen=True, slots=True)
class Prop:
    """A primitive property the rules can name: kind, dimension, shapes."""

    name: str
    kind: str  # qty | bool | vec
    dim: Dim
    shapes: frozenset[str]
    doc: str
    directed: bool = True  # vectors only: False for a cylinder axis (its sign means nothing)


PROPS: dict[str, Prop] = {
    p.name: p
    for p in [
        Prop("normal", "vec", DIMENSIONLESS, frozenset({"plane"}), "unit normal, to the free side"),
        Prop("axis", "vec", DIMENSIONLESS, frozenset({"cylinder"}), "unit axis", directed=False),
        Prop("area", "qty", AREA, frozenset({"plane"}), "area of the inlier region"),
        Prop("extent_major", "qty", LENGTH, frozenset({"plane"}), "in-plane length, major axis"),
        Prop("extent_minor", "qty", LENGTH, frozenset({"plane"}), "in-plane length, minor axis"),
        Prop("radius", "qty", LENGTH, frozenset({"cylinder", "sphere"}), "radius"),
        Prop("diameter", "qty", LENGTH, frozenset({"cylinder", "sphere"}), "2 x radius"),
        Prop("length", "qty", LENGTH, frozenset({"cylinder"}), "inlier extent along the axis"),
        Prop("height", "qty", LENGTH, ALL, "height of the centroid / centre above the floor"),
        Prop("horizontal_extent", "qty", LENGTH, ALL, "extent across the up direction"),
        Prop("vertical_extent", "qty", LENGTH, ALL, "extent along the up direction"),
        Prop("top_height", "qty", LENGTH, ALL, "height + vertical_extent / 2"),
        Prop("bottom_height", "qty", LENGTH, ALL, "height - vertical_extent / 2"),
        Prop("camera_distance", "qty", LENGTH, ALL, "distance from the nearest camera"),
        Prop("robot_distance", "qty", LENGTH, ALL, "distance from robot_position (NaN if unknown)"),
        Prop("rms", "qty", LENGTH, ALL, "fit residual"),
        Prop("n_points", "qty", DIMENSIONLESS, ALL, "inlier count"),
        Prop(
            "free_standing",
            "bool",
            DIMENSIONLESS,
            ALL,
            "can move as a whole: the primitive's own field (geometry judges it from contacts), "
            "overridden by `extra`; true for primitives that do not carry it",
        ),
        Prop("attached", "bool", DIMENSIONLESS, ALL, "not free_standing"),
    ]
}

#: constant directions (resolved at evaluation time from the scene's `up`)
DIRECTIONS = ("up", "down")
FUNCTIONS = ("min", "max", "abs", "angle")

#: Table I validation strategies: action, measure, comparison sense, what it shows
STRATEGIES: dict[str, dict[str, Any]] = {
    "1a": {"actions": {("push",)}, "measure": "resistance", "sense": "resist"},
    "1b": {"actions": {("push",)}, "measure": "resistance", "sense": "give"},
    "2a": {
        "actions": {("grasp", "pull"), ("grasp", "lift")},
        "measure": "resistance",
        "sense": "resist",
    },
    "2b": {
        "actions": {("grasp", "pull"), ("grasp", "lift")},
        "measure": "resistance",
        "sense": "give",
    },
    "3": {"actions": {("push",)}, "measure": "displacement", "sense": "give"},
}
SENSE_OPS = {"resist": {">=", ">"}, "give": {"<=", "<"}}
MEASURE_DIM = {"resistance": FORCE, "displacement": LENGTH}
