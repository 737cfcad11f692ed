"""What a fit module is: the `ShapeModel` interface RANSAC drives, and its parameter dicts.

Each of `afford.geometry.fit.plane`, `cylinder` and `sphere` is a `ShapeModel` (a module that
provides these names), listed by shape name in `afford.geometry.fit.ransac.SHAPES`. Model
parameters are plain dicts, typed here: one hypothesis holds vectors of shape (3,) and floats;
a batch of K hypotheses the same keys with a leading K axis (`ransac.one`, `ransac.batch_of`).

The cylinder's ``axis_point`` is any point on the axis (where RANSAC's construction put it). The
typed primitive handed to the rules (`afford.geometry.primitives.Cylinder`) has a ``center``
instead: the middle of the inliers along the axis (`afford.geometry.properties`).
"""

from __future__ import annotations

from typing import Protocol, TypedDict

import numpy as np


class PlaneParams(TypedDict):
    """``normal · x + offset = 0``; ``normal`` unit (3,), ``offset`` in metres."""

    normal: np.ndarray
    offset: float | np.ndarray


class CylinderParams(TypedDict):
    """``axis`` unit (3,) (its sign means nothing), ``axis_point`` (3,) on it, m; ``radius`` m."""

    axis: np.ndarray
    axis_point: np.ndarray
    radius: float | np.ndarray


class SphereParams(TypedDict):
    """``center`` (3,) and ``radius``, metres."""

    center: np.ndarray
    radius: float | np.ndarray


ShapeParams = PlaneParams | CylinderParams | SphereParams


class ShapeModel(Protocol):
    """The interface of one fit module, as `afford.geometry.fit.ransac` uses it."""

    #: Shape name, the key of the module in ``ransac.SHAPES``.
    NAME: str
    #: Oriented points in one minimal sample.
    N_SAMPLES: int

    def from_samples(
        self,
        p: np.ndarray,
        n: np.ndarray,
        cos_tol: float,
        radius_range: tuple[float, float],
    ) -> tuple[dict, np.ndarray]:
        """A batch of K hypotheses from (K, N_SAMPLES, 3) points and normals, and a (K,) mask
        of the plausible ones (normals within ``cos_tol`` of the model; radius in range)."""
        ...

    def distance(self, params: dict, points: np.ndarray) -> np.ndarray:
        """(K, M) point-to-surface distances of a batch of hypotheses, m."""
        ...

    def residuals(
        self, params: dict, points: np.ndarray, normals: np.ndarray
    ) -> tuple[np.ndarray, np.ndarray]:
        """(K, M) distances and |cos| of the angle between each normal and the model's."""
        ...

    def refine(self, points: np.ndarray, normals: np.ndarray, params: dict) -> dict:
        """One hypothesis refitted on its inliers by least squares."""
        ...
