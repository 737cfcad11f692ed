"""Typed primitives: what geometry hands to the engine.

All quantities are SI (metres, square metres, radians) in the world frame of the scene, whose up
direction is known. These models hold parameters and derived properties only; the inlier points
stay with the caller as indices / per-point labels (never copied into the model).

The engine reads the properties by name (``normal``, ``area``, ``radius``, ...), so renaming a field
here is a schema change (``afford.extract/N``).
"""

from __future__ import annotations

from typing import Annotated, Literal

from pydantic import BaseModel, ConfigDict, Field

Vector = tuple[float, float, float]


class _Primitive(BaseModel):
    # defer_build: a model's validator is built when it is first used, not at import (a grid-path
    # frame makes no sphere, and nothing validates the base class): 10-20 ms of a fresh process
    model_config = ConfigDict(frozen=True, extra="forbid", defer_build=True)

    id: int = Field(ge=0, description="index of the primitive in its scene")
    n_points: int = Field(ge=0, description="input points assigned to the primitive")
    rms: float = Field(
        ge=0, description="fit residual: RMS point-to-surface distance of the inliers, m"
    )
    seed: int = Field(description="RANSAC seed used for this fit")
    segment: int = Field(
        default=-1,
        description="segment the primitive came from (the id in --segments); -1: none or the "
        "pool of segments too small to fit alone; -2, -3, ...: a group of left-over points of "
        "the fine pass for thin cylinders",
    )
    camera_distance: float = Field(
        default=0.0,
        description="distance of the centroid / centre from the nearest camera, m "
        "(NaN, null in JSON, when the sensor positions are unknown)",
    )
    height: float = Field(
        default=0.0, description="height of the centroid above the lowest support plane (floor), m"
    )
    free_standing: bool = Field(
        default=True,
        description="whether the primitive can be pushed or lifted as a whole, judged from its "
        "contacts (afford.geometry.attachment); True when not judged",
    )
    attachment: str = Field(
        default="", description="why free_standing holds or not (the deciding contact)"
    )

    def to_json(self) -> dict[str, object]:
        """``{"id", "type", "n_points", "params"}`` as in the ``afford.extract/1`` JSON."""
        params = self.model_dump(mode="json", exclude={"id", "type", "n_points"})
        return {"id": self.id, "type": self.type, "n_points": self.n_points, "params": params}


class Plane(_Primitive):
    """A planar patch: ``normal · x + offset = 0``, normal pointing to the free (observed) side."""

    type: Literal["plane"] = "plane"
    normal: Vector = Field(description="unit normal, towards the side the sensor saw")
    offset: float = Field(description="plane offset d in n·x + d = 0, m")
    centroid: Vector = Field(description="mean of the inliers, m")
    area: float = Field(ge=0, description="area of the inlier region (occupied cells), m²")
    extent: tuple[float, float] = Field(
        description="in-plane lengths (major, minor) of the tightest bounding rectangle, m"
    )
    axes: tuple[Vector, Vector] = Field(description="in-plane unit axes of extent (major, minor)")
    top_height: float | None = Field(
        default=None,
        description="height of the highest inliers above the floor (99.5th percentile), m; "
        "None: derive it from height and extent",
    )
    bottom_height: float | None = Field(
        default=None,
        description="height of the lowest inliers above the floor (0.5th percentile), m",
    )


class Cylinder(_Primitive):
    """A cylinder segment around an axis through ``center``."""

    type: Literal["cylinder"] = "cylinder"
    axis: Vector = Field(description="unit axis direction; sign chosen so that axis · up ≥ 0")
    center: Vector = Field(description="point on the axis at the middle of the inlier extent, m")
    radius: float = Field(gt=0, description="radius, m")
    length: float = Field(ge=0, description="extent of the inliers along the axis, m")


class Sphere(_Primitive):
    """A sphere (cap)."""

    type: Literal["sphere"] = "sphere"
    center: Vector = Field(description="centre, m")
    radius: float = Field(gt=0, description="radius, m")


Primitive = Annotated[Plane | Cylinder | Sphere, Field(discriminator="type")]

__all__ = ["Cylinder", "Plane", "Primitive", "Sphere", "Vector"]
