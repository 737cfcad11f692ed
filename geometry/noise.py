"""Depth-dependent sensor noise, which sets every fit threshold in Algorithm 1.

A fixed threshold splits far walls into slabs and lets depth quantisation create fake planes;
thresholds therefore grow with the distance from the sensor. The default is the structured-light
(Kinect v1) model of Khoshelham & Elberink (2012): axial σ = σ0 + σ2·(z − z0)² plus the
disparity quantisation step q = z² / (f·b / step) (uniform, variance q²/12).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from scipy.spatial import cKDTree

from ._types import row_dot


@dataclass(frozen=True, slots=True)
class NoiseModel:
    """Axial depth noise of a sensor as a function of range.

    Attributes
    ----------
    sigma0_m, sigma2_per_m, z0_m :
        σ(z) = sigma0_m + sigma2_per_m · (z − z0_m)², metres (z in metres).
    quant_per_m : float
        Disparity quantisation: step q(z) = quant_per_m · z² (m); 0 for sensors without it.
    """

    sigma0_m: float = 0.0012
    sigma2_per_m: float = 0.0019
    z0_m: float = 0.4
    quant_per_m: float = 1.0 / 315.0

    def sigma(self, z_m: npt.ArrayLike) -> npt.NDArray[np.float64]:
        """Standard deviation (m) of a depth reading at range ``z_m`` (m), quantisation included."""
        z = np.asarray(z_m, dtype=np.float64)
        axial = self.sigma0_m + self.sigma2_per_m * (z - self.z0_m) ** 2
        q = self.quant_per_m * z**2
        return np.sqrt(axial**2 + q**2 / 12.0)


#: Named noise models for ``--sensor``. Values for RealSense D4xx from Intel's depth RMS
#: formula at a typical 848 px / 50 mm baseline set-up (≈ 2 % of range at 4 m); laser: ~1 cm flat.
NOISE_MODELS: dict[str, NoiseModel] = {
    "kinect": NoiseModel(),
    "realsense": NoiseModel(sigma0_m=0.001, sigma2_per_m=0.0012, z0_m=0.2, quant_per_m=1.0 / 600.0),
    "laser": NoiseModel(sigma0_m=0.004, sigma2_per_m=0.0, z0_m=0.0, quant_per_m=0.0),
    "stereo": NoiseModel(sigma0_m=0.0015, sigma2_per_m=0.003, z0_m=0.3, quant_per_m=1.0 / 300.0),
}


def nearest_sensor_distance(points: np.ndarray, sensors: np.ndarray) -> np.ndarray:
    """Distance (N,) of each point to the nearest of the (F, 3) ``sensors``, m: the range whose
    noise `NoiseModel.sigma` gives. One pass per sensor for a few (the sums a KD-tree would
    form, so the same bits), a KD-tree for many."""
    points = np.asarray(points, dtype=np.float64)
    if not len(points):
        return np.zeros(0)
    if len(sensors) > 16:
        return cKDTree(sensors).query(points, workers=-1)[0]
    best = np.full(len(points), np.inf)
    for c in sensors:
        d = points - c
        np.minimum(best, row_dot(d, d), out=best)
    return np.sqrt(best)
