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
        from scipy.spatial import cKDTree  # imported when used: ~0.3 s of a fresh process

        return cKDTree(sensors).query(points, workers=-1)[0]
    best = np.full(len(points), np.inf)
    for c in sensors:
        d = points - c
        np.minimum(best, row_dot(d, d), out=best)
    return np.sqrt(best)


#: Cell of the residual estimate (`noise_from_data`), m: narrow enough that most cells hold one
#: surface and range changes little across one, wide enough for ~100 points of a far wall.
#: Tuned on the generated scenes' seeds 0-1 (0.1, 0.15, 0.25 tried; the widest truncates
#: nothing but lets curvature and edges into more cells).
NOISE_CELL_M = 0.15


def _cell_residuals(points: np.ndarray, cell_m: float, min_points: int):
    """Per occupied cell of ``cell_m``: the cell of each point, the RMS residual (m) of a plane
    fitted to the cell's points, and whether the cell is planar enough to say (N >= min_points,
    in-plane spread at least twice the residual both ways)."""
    from .voxel import group_keys, voxel_keys

    keys, dims = voxel_keys(points, cell_m)
    cells, cell_of, count = group_keys(keys)
    n = len(cells)
    centre = points - points.min(axis=0)  # numerically tame sums
    s1 = np.stack([np.bincount(cell_of, weights=centre[:, k], minlength=n) for k in range(3)], 1)
    mean = s1 / count[:, None]
    cov = np.zeros((n, 3, 3))
    for a in range(3):
        for b in range(a, 3):
            s = np.bincount(cell_of, weights=centre[:, a] * centre[:, b], minlength=n) / count
            cov[:, a, b] = cov[:, b, a] = s - mean[:, a] * mean[:, b]
    lam = np.linalg.eigvalsh(cov).clip(min=0.0)
    sigma = np.sqrt(lam[:, 0])
    ok = (count >= min_points) & (lam[:, 1] >= 4.0 * lam[:, 0])
    return cells, dims, cell_of, sigma, ok


def noise_from_data(
    points: npt.ArrayLike,
    model: NoiseModel,
    *,
    cell_m: float = NOISE_CELL_M,
    min_points: int = 60,
    range_bounds_m: tuple[float, float] = (0.4, 6.0),
    obliquity: float = 1.0,
    field: bool = False,
) -> npt.NDArray[np.float64] | NoiseRangeField:
    """The range (m) at which ``model`` predicts the noise each point shows, from the data alone.

    For a cloud without sensor positions (a fused SLAM map), the range that sets every
    threshold is unknown; the noise it stands for is not: it is the scatter of the points about
    the surface they sample. Each ``cell_m`` cell of the cloud gets the RMS residual of its
    points about their total-least-squares plane (the smallest eigenvalue of their covariance,
    as in PCA normal estimation); curvature, edges and a second surface only add to it, so a
    cell takes the median residual of the planar cells among itself and its 26 neighbours
    (range varies slowly, clutter does not; the minimum would be biased low by half). That
    residual, quantisation terraces included, is inverted through
    ``model.sigma`` to an equivalent range: the thresholds and normal radii that grow with range
    then grow with the noise actually seen. Cells with no planar neighbour take the median.

    Departure from the sensor model: the residual is measured along the surface normal, the
    model's σ along the ray; on oblique surfaces the estimate is the smaller, normal one, which
    is the one a point-to-plane threshold compares against. ``obliquity`` multiplies it before
    the inversion: 1/cos of the typical incidence at which surfaces were seen.

    Returns
    -------
    (N,) float64, or NoiseRangeField with ``field``
        Equivalent range per point, clipped to ``range_bounds_m``; with ``field``, the cell
        grid itself, to look the range up at other points.
    """
    p = np.asarray(points, dtype=np.float64)
    lo, hi = range_bounds_m
    if len(p) == 0:
        return np.zeros(0)
    cells, dims, cell_of, sigma, ok = _cell_residuals(p, cell_m, min_points)
    if not ok.any():
        ok = np.ones_like(ok)  # no planar cell: every cell's own residual
    # each cell: the median over itself and its 26 neighbours of the planar cells' residuals
    stride = np.array([dims[1] * dims[2], dims[2], 1])
    around = np.full((len(cells), 27), np.nan)
    offsets = np.array(np.meshgrid([-1, 0, 1], [-1, 0, 1], [-1, 0, 1])).reshape(3, -1).T
    for k, off in enumerate(offsets):
        want = cells + int(off @ stride)
        pos = np.searchsorted(cells, want).clip(max=len(cells) - 1)
        hit = (cells[pos] == want) & ok[pos]
        around[hit, k] = sigma[pos[hit]]
    seen = np.isfinite(around).any(axis=1)
    smallest = np.full(len(cells), float(np.median(sigma[ok])))
    smallest[seen] = np.nanmedian(around[seen], axis=1)
    z = np.linspace(lo, hi, 512)
    s = model.sigma(z)  # increasing beyond z0
    z_cell = np.interp(obliquity * smallest, s, z)
    if field:
        return NoiseRangeField(cells, dims, p.min(axis=0), cell_m, z_cell)
    return z_cell[cell_of]


@dataclass(frozen=True, eq=False)
class NoiseRangeField:
    """The equivalent range of `noise_from_data` on its grid of cells, to look up at any point
    (the finer voxels of later stages); points in no estimated cell take the median range."""

    cells: np.ndarray
    dims: np.ndarray
    origin_m: np.ndarray
    cell_m: float
    range_m: np.ndarray

    def __call__(self, points: np.ndarray) -> np.ndarray:
        """Equivalent range (m) at each of the (N, 3) ``points``."""
        ijk = np.floor((np.asarray(points) - self.origin_m) / self.cell_m).astype(np.int64)
        inside = np.all((ijk >= 0) & (ijk < self.dims), axis=1)
        keys = (ijk[:, 0] * self.dims[1] + ijk[:, 1]) * self.dims[2] + ijk[:, 2]
        pos = np.searchsorted(self.cells, keys).clip(max=len(self.cells) - 1)
        hit = inside & (self.cells[pos] == keys)
        return np.where(hit, self.range_m[pos], float(np.median(self.range_m)))
