"""A simulated Kinect v1: pinhole cameras, look-at poses and the depth noise model.

The noise model is the Kinect model of :mod:`afford.geometry.noise`: axial sigma(z) = 0.0012 +
0.0019·(z - 0.4)² m [1]_, disparity quantised to 1/8 pixel with a 7.5 cm baseline and a 525 px
focal length (depth steps z²/315 m: 1.3 cm at 2 m, 2.9 cm at 3 m), range 0.4-4 m, dropout at grazing
incidence (probability rising linearly from 0 at 70° to 1 at 85°, always beyond) and a small
fraction of flying pixels at depth edges (interpolated between the two sides of the edge).

The quantisation constants are sensor properties: they stay the same when the images are
rendered at a lower resolution.

References
----------
.. [1] C. V. Nguyen, S. Izadi, D. Lovell, "Modeling Kinect Sensor Noise for Improved 3D
       Reconstruction and Tracking", 3DIMPVT 2012.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .._types import Vec3, unit

KINECT_WIDTH_PX = 640
KINECT_HEIGHT_PX = 480
KINECT_FOCAL_PX = 525.0


@dataclass(frozen=True)
class KinectNoise:
    """Parameters of the simulated Kinect v1 depth noise (SI units, degrees only in names).

    Attributes
    ----------
    sigma_0_m, sigma_2_m_per_m2, sigma_z0_m : float
        Axial noise sigma(z) = sigma_0_m + sigma_2_m_per_m2 · (z - sigma_z0_m)², m.
    focal_px, baseline_m, subpixel : float, float, int
        Disparity d = focal_px · baseline_m / z is rounded to 1/subpixel pixel.
    min_range_m, max_range_m : float
        Depths outside this range are invalid.
    dropout_start_deg, dropout_end_deg : float
        Incidence angles (ray vs surface normal) between which the dropout probability rises
        linearly from 0 to 1; beyond ``dropout_end_deg`` every return is lost.
    flying_probability : float
        Probability that a pixel on a depth edge becomes a flying pixel.
    edge_jump_m, edge_jump_rel : float
        A pixel is on a depth edge when a 4-neighbour differs by more than
        ``max(edge_jump_m, edge_jump_rel · z)``.
    """

    sigma_0_m: float = 0.0012
    sigma_2_m_per_m2: float = 0.0019
    sigma_z0_m: float = 0.4
    focal_px: float = KINECT_FOCAL_PX
    baseline_m: float = 0.075
    subpixel: int = 8
    min_range_m: float = 0.4
    max_range_m: float = 4.0
    dropout_start_deg: float = 70.0
    dropout_end_deg: float = 85.0
    flying_probability: float = 0.3
    edge_jump_m: float = 0.05
    edge_jump_rel: float = 0.03

    def axial_sigma_m(self, z_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Axial (depth) noise standard deviation at depth ``z_m``, m."""
        z = np.asarray(z_m, dtype=np.float64)
        return self.sigma_0_m + self.sigma_2_m_per_m2 * (z - self.sigma_z0_m) ** 2

    def depth_step_m(self, z_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Spacing of the quantised depth levels at depth ``z_m`` (≈ z²/315 m for a Kinect)."""
        z = np.asarray(z_m, dtype=np.float64)
        return z * z / (self.focal_px * self.baseline_m * self.subpixel)

    def quantise(self, z_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Depth after rounding the disparity to 1/subpixel pixel, m (NaN stays NaN)."""
        z = np.asarray(z_m, dtype=np.float64)
        fb = self.focal_px * self.baseline_m
        with np.errstate(divide="ignore", invalid="ignore"):
            disparity = np.round(fb / z * self.subpixel) / self.subpixel
            return np.where(disparity > 0, fb / disparity, np.nan)

    def keep_probability(self, cos_incidence: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Probability that a return at this incidence (|cos| of ray vs normal) survives."""
        ang = np.degrees(np.arccos(np.clip(np.abs(np.asarray(cos_incidence)), 0.0, 1.0)))
        span = max(self.dropout_end_deg - self.dropout_start_deg, 1e-9)
        return np.clip((self.dropout_end_deg - ang) / span, 0.0, 1.0)


KINECT = KinectNoise()


def intrinsics(width: int, height: int) -> npt.NDArray[np.float64]:
    """3x3 pinhole matrix of a Kinect-like depth camera rendered at ``width x height``.

    The focal length is 525 px at 640 pixels wide and scales with the width (the field of view
    stays the Kinect's); the principal point is the image centre ``((W - 1)/2, (H - 1)/2)``.
    """
    f = KINECT_FOCAL_PX * width / KINECT_WIDTH_PX
    return np.array([[f, 0.0, (width - 1) / 2.0], [0.0, f, (height - 1) / 2.0], [0.0, 0.0, 1.0]])


def camera_rays(k: npt.NDArray[np.float64], width: int, height: int) -> npt.NDArray[np.float64]:
    """Ray directions in the camera optical frame with z = 1, row-major pixels, (H·W, 3)."""
    u, v = np.meshgrid(np.arange(width, dtype=np.float64), np.arange(height, dtype=np.float64))
    d = np.ones((height * width, 3))
    d[:, 0] = (u.ravel() - k[0, 2]) / k[0, 0]
    d[:, 1] = (v.ravel() - k[1, 2]) / k[1, 1]
    return d


def look_at(eye: npt.ArrayLike, target: npt.ArrayLike) -> npt.NDArray[np.float64]:
    """4x4 ``T_world_camera`` of an optical frame (x right, y down, z forward) at ``eye``.

    The camera looks at ``target`` with no roll (its x axis is horizontal, world z up).
    """
    eye_w: Vec3 = np.asarray(eye, dtype=np.float64)
    forward = unit(np.asarray(target, dtype=np.float64) - eye_w, name="view direction")
    right = unit(np.cross(forward, [0.0, 0.0, 1.0]), name="camera x axis (looking straight down?)")
    down = np.cross(forward, right)
    t = np.eye(4)
    t[:3, 0], t[:3, 1], t[:3, 2], t[:3, 3] = right, down, forward, eye_w
    return t


NOISELESS = KinectNoise(
    sigma_0_m=0.0,
    sigma_2_m_per_m2=0.0,
    subpixel=0,
    dropout_start_deg=90.0,
    dropout_end_deg=90.0,
    flying_probability=0.0,
)
"""Exact depths: no noise, quantisation, dropout or flying pixels; the 0.4-4 m range is kept."""
