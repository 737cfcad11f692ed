"""Array aliases and input checks shared by the geometry stages."""

from __future__ import annotations

from typing import Annotated

import numpy as np
import numpy.typing as npt

Points = Annotated[npt.NDArray[np.float64], "(N, 3) metres"]
Normals = Annotated[npt.NDArray[np.float64], "(N, 3) unit vectors"]
Vec3 = Annotated[npt.NDArray[np.float64], "(3,)"]
Indices = Annotated[npt.NDArray[np.intp], "(K,) indices into the caller's cloud"]
Mask = Annotated[npt.NDArray[np.bool_], "(N,)"]


def as_points(points: npt.ArrayLike, *, name: str = "points", allow_empty: bool = False) -> Points:
    """``points`` as a C-contiguous (N, 3) float64 array of finite values, else ValueError."""
    arr = np.ascontiguousarray(points, dtype=np.float64)
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"{name}: expected an (N, 3) array, got shape {arr.shape}")
    if not allow_empty and arr.shape[0] == 0:
        raise ValueError(f"{name}: no points")
    if not np.isfinite(arr).all():
        raise ValueError(f"{name}: {int((~np.isfinite(arr).all(1)).sum())} points are not finite")
    return arr


def unit(v: npt.ArrayLike, *, name: str = "vector") -> Vec3:
    """Return ``v`` scaled to unit length; raise ValueError for a zero or non-finite vector."""
    arr = np.asarray(v, dtype=np.float64).reshape(3)
    n = float(np.linalg.norm(arr))
    if not np.isfinite(n) or n < 1e-12:
        raise ValueError(f"{name}: cannot normalise {arr.tolist()}")
    return arr / n


def row_dot(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """Row-wise dot products (M,) of two (M, 3) arrays, summed in the order of
    ``(a * b).sum(axis=1)`` (same bits) but column by column: a reduction along a length-3
    axis is several times slower."""
    return a[:, 0] * b[:, 0] + a[:, 1] * b[:, 1] + a[:, 2] * b[:, 2]
