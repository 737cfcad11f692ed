"""What a cloud-file reader returns before it becomes a `Scene`, and shared helpers."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np
import numpy.typing as npt

__all__ = [
    "MAX_COORD_M",
    "CloudData",
    "colors_from_columns",
    "finite_rows",
    "points_from_columns",
    "typed_column",
    "unpack_rgb",
]

MAX_COORD_M = 1e4
"""A coordinate or depth beyond this many metres is corrupt data, not a scene (any unit: the
cloud readers check it after ``scale``)."""


@dataclass(frozen=True, eq=False)
class CloudData:
    """The raw contents of one cloud file.

    Attributes
    ----------
    points : (N, 3) float64
        Coordinates in file order, in the file's units; NaN rows are the file's invalid points.
    colors : (N, 3) uint8 or None
        RGB per point when the file has colour.
    fields : dict of (N,) or (N, k) arrays
        Every other per-point field (``label``, ``intensity``, normals...), in file order.
    meta : dict
        Format details: ``format``, ``encoding``, ``width``/``height`` for organized clouds, ...
    """

    points: npt.NDArray[np.float64]
    colors: npt.NDArray[np.uint8] | None = None
    fields: dict[str, np.ndarray] = field(default_factory=dict)
    meta: dict[str, object] = field(default_factory=dict)

    @property
    def n_points(self) -> int:
        """Number of points, invalid ones included."""
        return int(self.points.shape[0])


def unpack_rgb(packed: np.ndarray) -> npt.NDArray[np.uint8]:
    """Split packed colours into (N, 3) uint8 RGB.

    Parameters
    ----------
    packed : (N,) float32 or uint32 / int32
        PCL's packing: a ``float32`` whose 4 bytes hold ``0x00RRGGBB`` (``rgb`` of type ``F``; the
        bits are reinterpreted, never cast), or an integer ``0xAARRGGBB`` (``rgba`` of type ``U``).

    Returns
    -------
    (N, 3) uint8
    """
    arr = np.ascontiguousarray(packed)
    if arr.dtype.kind == "f":
        bits = arr.astype(np.float32, copy=False).view(np.uint32)
    else:
        bits = arr.astype(np.uint32, copy=False)
    rgb = np.empty((bits.shape[0], 3), dtype=np.uint8)
    rgb[:, 0] = (bits >> 16) & 0xFF
    rgb[:, 1] = (bits >> 8) & 0xFF
    rgb[:, 2] = bits & 0xFF
    return rgb


def colors_from_columns(cols: np.ndarray) -> npt.NDArray[np.uint8]:
    """(N, 3) colour columns in 0..255 or 0..1 (floats) -> uint8 RGB."""
    raw = np.asarray(cols)
    with np.errstate(invalid="ignore"):  # a signalling NaN sets FE_INVALID when widened
        c = raw.astype(np.float64)
    finite = c[np.isfinite(c)]
    if raw.dtype.kind == "f" and finite.size and finite.max() <= 1.0:
        c = c * 255.0
    return np.clip(np.rint(np.nan_to_num(c)), 0, 255).astype(np.uint8)


def finite_rows(points: np.ndarray) -> npt.NDArray[np.bool_]:
    """(N,) bool: the rows of an (N, K) array whose every value is finite.

    ``np.isfinite(points).all(axis=1)`` computed one column at a time: numpy reduces a short
    last axis row by row, 15 ms for a 640 x 480 cloud against under 1 ms column by column.
    """
    if points.shape[1] == 0:
        return np.ones(points.shape[0], dtype=bool)
    ok = np.isfinite(points[:, 0])
    for k in range(1, points.shape[1]):
        ok &= np.isfinite(points[:, k])
    return ok


def points_from_columns(*columns: np.ndarray) -> npt.NDArray[np.float64]:
    """(N,) x, y, z columns (any numeric dtype) -> (N, 3) float64, non-finite rows all NaN.

    A signalling NaN in float32 data (a flipped bit can make one) raises the FPU's invalid
    flag when widened, which numpy reports as a RuntimeWarning; it is an invalid point like any
    other NaN, so the flag is ignored for this one cast.
    """
    with np.errstate(invalid="ignore"):
        xyz = np.stack(columns, axis=-1).astype(np.float64)
    bad = ~finite_rows(xyz)
    if bad.any():
        xyz[bad] = np.nan
    return xyz


def typed_column(path, values: np.ndarray, dtype: np.dtype, *, name: str, what: str) -> np.ndarray:
    """Float64 values parsed from text -> the file's declared ``dtype``, refusing misfits.

    Integers must be finite, whole and within ``dtype``'s range (a cast would wrap them or
    warn); floats must be NaN / inf or within its range (a cast would overflow with a warning).
    Raises `SceneReadError` naming the field and the first point that does not fit.
    """
    from ._errors import SceneReadError

    dtype = np.dtype(dtype)
    with np.errstate(invalid="ignore"):
        if dtype.kind == "f":
            ok = ~np.isfinite(values) | (np.abs(values) <= np.finfo(dtype).max)
        else:
            info = np.iinfo(dtype)
            ok = np.isfinite(values) & (values >= info.min) & (values <= info.max)
            ok &= values == np.round(values)
    if not ok.all():
        flat_ok = ok.reshape(len(values), -1)
        first = int(np.flatnonzero(~flat_ok.all(axis=1))[0])
        bad = values.reshape(len(values), -1)[first][~flat_ok[first]][0]
        raise SceneReadError(
            path,
            f"{what} point {first}: field {name!r} holds {bad:g}, which does not fit its type "
            f"{dtype.name}",
            field=name,
        )
    return values.astype(dtype)
