"""Parameters and result of :func:`afford.geometry.decompose.extract_primitives`."""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field

import numpy as np

from ..noise import NOISE_MODELS
from ..primitives import Cylinder, Plane, Sphere

__all__ = ["ExtractParams", "Extraction", "Progress"]


Progress = Callable[[str, float], None]

#: Values of :attr:`ExtractParams.path`.
PATHS = ("auto", "grid", "points")


@dataclass(frozen=True)
class ExtractParams:
    """Tuning parameters of :func:`extract_primitives` (SI units; counts in voxel points).

    Attributes
    ----------
    voxel_m : voxel size of the working cloud, m.
    tau_min : τmin, smallest primitive (and remaining point set) worth fitting, voxel points.
    tau_max : τmax, most points one RANSAC iteration scores; larger sets are subsampled.
    sensor : noise model name in :data:`afford.geometry.noise.NOISE_MODELS`.
    eps_sigmas : inlier distance threshold in noise standard deviations at the point's range.
    eps_min_m, eps_max_m : bounds of that threshold, m.
    normal_tol_deg, normal_tol_far_deg : normal tolerance near (≤ 1.5 m) and from 3.5 m range, deg.
    normal_radius_m : smallest normal-estimation radius, m (grows with range).
    cluster_tolerance_m : Euclidean clustering link length, m.
    radius_range_m : accepted cylinder radii, m (a tunnel is a cylinder too).
    sphere_radius_range_m : accepted sphere radii, m.
    plane_preference : a curved model loses to the plane when the plane explains this fraction
        of its score.
    flat_fraction : a curved model also loses when one plane found among its own inliers
        scores this fraction of it.
    min_plane_width_m : planar clusters narrower than this (m) are left to the thin pass.
    strip_width_m : planar clusters narrower than this (m) are re-tested as cylinders.
    merge_gap_m : pieces of one curved surface (same model) closer than this (m) are merged,
        bridging the occlusion shadows of thin objects in front of them.
    min_arc_deg : a curved model must be seen over at least this arc round its axis (cylinder)
        or centre (sphere), deg, or it is a plane within the noise.
    knn : neighbourhood size of localised sampling.
    max_primitives : hard cap on primitives per scene.
    thin_pass : run the fine pass for thin cylinders on left-over raw points.
    thin_voxel_m, thin_max_radius_m, thin_tau_min : the fine pass's voxel, largest radius and
        smallest primitive (fine voxel points).
    step_m : smallest step edge (m) that splits one plane fit into layers (a door proud of its
        carcass), see :func:`afford.geometry.decompose.split_steps`.
    attachment : decide each primitive's ``free_standing`` from its contacts
        (:mod:`afford.geometry.attachment`); off, every primitive is free-standing.
    grid_clutter : on the grid path, also fit what the grid leaves (Algorithm 1 on each image
        component of the residual pixels: `GridParams.residual_pass`), for small objects;
        0.01-0.25 s CPU more a recorded frame. On by default (``afford extract --no-clutter``
        turns it off); the points path ignores it.
    noise_from_data : without sensor positions (a bare fused cloud), estimate the noise scale
        from the data (:func:`afford.geometry.noise.noise_from_data`: local plane residuals,
        turned into the range at which the sensor model shows them) and scale every
        threshold with it; off, every point is taken at a fixed 1.5 m.
    noise_cell_m : cell of that residual estimate, m.
    noise_obliquity : the residual is measured along the surface normal, the sensor noise
        along the ray: 1/cos of the typical incidence, by which the residual is multiplied.
    path : ``"auto"``, ``"grid"`` or ``"points"``: which decomposition runs. ``"grid"`` is the
        organised-frame path (:mod:`afford.geometry.organised`: the image grid gives the
        neighbours, cells the fits); ``"points"`` the voxel, KD-tree and RANSAC path below;
        ``"auto"`` the grid path for one organised frame (organised PCD, one RGB-D frame) and
        the points path for every other scene. Default ``"auto"`` with ``grid_clutter``, the one
        default of the library, ``afford extract``, the HTTP service and ``afford test``
        (session 9: on the recorded frames the grid path with its clutter stages finds more of
        the real curved objects with fewer false ones, ``bench/curved_truth.py``, in 0.6-1 s a
        recorded frame instead of 0.7-3.4 s, docs/performance.md; until then the library's
        default was ``"points"`` without clutter). Pass ``path="points"`` for the voxel/RANSAC
        path on every scene.
    max_incidence_deg : plane fits seen at a median incidence beyond this (deg) are veils of
        flying pixels, not surfaces, and are dropped (only when the sensor positions are known).
    """

    voxel_m: float = 0.015
    tau_min: int = 150
    tau_max: int = 12000
    sensor: str = "kinect"
    eps_sigmas: float = 3.5
    eps_min_m: float = 0.006
    eps_max_m: float = 0.08
    normal_tol_deg: float = 25.0
    normal_tol_far_deg: float = 50.0
    normal_radius_m: float = 0.035
    cluster_tolerance_m: float = 0.05
    radius_range_m: tuple[float, float] = (0.01, 3.0)
    sphere_radius_range_m: tuple[float, float] = (0.01, 1.0)
    plane_preference: float = 0.8
    min_arc_deg: float = 75.0
    min_plane_width_m: float = 0.08
    strip_width_m: float = 0.3
    merge_gap_m: float = 0.25
    flat_fraction: float = 0.65
    knn: int = 24
    max_primitives: int = 300
    thin_pass: bool = True
    thin_voxel_m: float = 0.005
    thin_max_radius_m: float = 0.06
    thin_tau_min: int = 80
    step_m: float = 0.01
    max_incidence_deg: float = 85.0
    noise_from_data: bool = True
    noise_cell_m: float = 0.15
    noise_obliquity: float = 1.0
    attachment: bool = True
    path: str = "auto"
    grid_clutter: bool = True

    def __post_init__(self) -> None:
        if self.path not in PATHS:
            raise ValueError(f"path: unknown {self.path!r}; choose from {', '.join(PATHS)}")
        if self.sensor not in NOISE_MODELS:
            raise ValueError(f"sensor: unknown {self.sensor!r}; choose from {sorted(NOISE_MODELS)}")
        for name in (
            "voxel_m",
            "eps_min_m",
            "eps_max_m",
            "normal_radius_m",
            "cluster_tolerance_m",
            "thin_voxel_m",
            "thin_max_radius_m",
            "noise_cell_m",
        ):
            if not getattr(self, name) > 0:
                raise ValueError(f"{name} must be > 0, got {getattr(self, name)}")
        if not 3 <= self.tau_min < self.tau_max:
            raise ValueError(f"need 3 <= tau_min < tau_max, got {self.tau_min}, {self.tau_max}")
        lo, hi = self.radius_range_m
        if not 0 < lo < hi:
            raise ValueError(
                f"radius_range_m must satisfy 0 < min < max, got {self.radius_range_m}"
            )


@dataclass(frozen=True)
class Extraction:
    """Result of :func:`extract_primitives`.

    ``labels`` has one entry per input point (``scene.points``), the primitive id or -1;
    ``segments`` likewise the segment id (or None when no segmentation was given or computed).
    """

    primitives: tuple[Plane | Cylinder | Sphere, ...]
    labels: np.ndarray
    segments: np.ndarray | None
    timings_s: dict[str, float]
    params: ExtractParams
    stats: dict[str, object] = field(default_factory=dict)
