"""Per-property columns: the primitives of one shape as one numpy array per property (SI).

`build_columns` is what compiled clauses run over (`afford.engine._nodes`); `extra_columns`
checks the caller's extra per-primitive values (``free_standing`` and the like) first.
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from functools import cache
from itertools import chain
from operator import attrgetter
from typing import Any

import numpy as np

from ._diagnostics import EngineInputError
from ._props import PROPS, SHAPES


@cache
def _shape_names() -> dict[type, str]:
    """Shape name by primitive class (imported on first evaluation: checking a file needs no
    primitives)."""
    from afford.geometry.primitives import Cylinder, Plane, Sphere

    return {Plane: "plane", Cylinder: "cylinder", Sphere: "sphere"}


def unit_up(up: Sequence[float]) -> np.ndarray:
    u = np.asarray(up, dtype=float).reshape(-1)
    n = float(np.linalg.norm(u)) if u.shape == (3,) else 0.0
    if u.shape != (3,) or not math.isfinite(n) or n == 0.0:
        raise EngineInputError(f"up: expected a non-zero 3-vector, got {up!r}")
    return u / n


def shape_of(p: Any) -> str:
    shape = _shape_names().get(type(p))
    if shape is None:
        raise EngineInputError(
            f"primitive {getattr(p, 'id', '?')}: expected Plane, Cylinder or Sphere, "
            f"got {type(p).__name__}"
        )
    return shape


def build_columns(
    shape: str,
    prims: Sequence[Any],
    *,
    up: np.ndarray,
    robot_position: Sequence[float] | None = None,
    extra: Mapping[str, np.ndarray] | None = None,
) -> dict[str, Any]:
    """One array per property for primitives of one shape (SI; vectors as (n, 3))."""
    n = len(prims)
    cols: dict[str, Any] = {"n": n, "up": up}
    f = lambda name: np.fromiter(map(attrgetter(name), prims), float, n)  # noqa: E731

    def v3(name: str) -> np.ndarray:
        flat = chain.from_iterable(map(attrgetter(name), prims))
        return np.fromiter(flat, float, 3 * n).reshape(n, 3)

    for name in ("height", "camera_distance", "rms", "n_points"):
        cols[name] = f(name)
    if shape == "plane":
        normal = v3("normal")
        normal /= np.linalg.norm(normal, axis=1, keepdims=True)
        ext = np.fromiter(
            chain.from_iterable(map(attrgetter("extent"), prims)), float, 2 * n
        ).reshape(n, 2)
        axes = np.fromiter(
            chain.from_iterable(chain.from_iterable(map(attrgetter("axes"), prims))), float, 6 * n
        ).reshape(n, 2, 3)
        cols.update(normal=normal, area=f("area"), extent_major=ext[:, 0], extent_minor=ext[:, 1])
        centre = v3("centroid")
        h = np.cross(normal, up)
        hn = np.linalg.norm(h, axis=1)
        flat = hn < 1e-6
        h = np.where(flat[:, None], axes[:, 0], h / np.where(flat, 1.0, hn)[:, None])
        vert = np.cross(h, normal)
        along_h = np.abs(np.einsum("nkj,nj->nk", axes, h))
        along_v = np.abs(np.einsum("nkj,nj->nk", axes, vert))
        # `vert` is the in-plane direction of steepest ascent; it rises by sin(tilt) = |n × up|
        # per metre, so a face's vertical extent is its extent along `vert` times that
        cols["horizontal_extent"] = np.where(flat, ext[:, 0], np.sum(ext * along_h, axis=1))
        cols["vertical_extent"] = np.sum(ext * along_v, axis=1) * hn
    else:
        r = f("radius")
        cols.update(radius=r, diameter=2 * r)
        centre = v3("center")
        if shape == "cylinder":
            axis = v3("axis")
            axis /= np.linalg.norm(axis, axis=1, keepdims=True)
            length = f("length")
            c = np.abs(axis @ up)
            s = np.sqrt(np.clip(1 - c * c, 0, 1))
            cols.update(axis=axis, length=length)
            cols["vertical_extent"] = length * c + 2 * r * s
            cols["horizontal_extent"] = length * s + 2 * r
        else:
            cols["vertical_extent"] = 2 * r
            cols["horizontal_extent"] = 2 * r
    cols["top_height"] = cols["height"] + cols["vertical_extent"] / 2
    cols["bottom_height"] = cols["height"] - cols["vertical_extent"] / 2
    if shape == "plane":  # planes carry heights measured on their points, where geometry did
        for name in ("top_height", "bottom_height"):
            given = np.array([getattr(p, name, None) for p in prims], dtype=float)  # None: NaN
            cols[name] = np.where(np.isfinite(given), given, cols[name])
    if robot_position is None:
        cols["robot_distance"] = np.full(n, np.nan)
    else:
        rp = np.asarray(robot_position, float).reshape(3)
        cols["robot_distance"] = np.linalg.norm(centre - rp, axis=1)
    cols["free_standing"] = np.array([getattr(p, "free_standing", True) for p in prims], bool)
    for name, values in (extra or {}).items():
        cols[name] = values
    if "free_standing" in (extra or {}) and "attached" not in (extra or {}):
        cols["attached"] = ~np.asarray(cols["free_standing"], bool)
    elif "attached" in (extra or {}) and "free_standing" not in (extra or {}):
        cols["free_standing"] = ~np.asarray(cols["attached"], bool)
    else:
        cols.setdefault("attached", ~cols["free_standing"])
    return cols


def extra_columns(extra, prims: Sequence[Any]) -> dict[str, np.ndarray]:
    """Validate ``extra`` (name -> sequence aligned with ``prims`` or mapping id -> value)."""
    out: dict[str, np.ndarray] = {}
    n = len(prims)
    for name, values in (extra or {}).items():
        prop = PROPS.get(name)
        if prop is None or prop.kind == "vec":
            raise EngineInputError(
                f"extra[{name!r}]: not a scalar property (known: "
                f"{', '.join(k for k, p in PROPS.items() if p.kind != 'vec')})"
            )
        dtype = bool if prop.kind == "bool" else float
        if isinstance(values, Mapping):
            default = prop.kind == "bool" and name == "free_standing"
            try:
                arr = np.array(
                    [values.get(p.id, default if dtype is bool else np.nan) for p in prims],
                    dtype=dtype,
                )
            except (TypeError, ValueError) as exc:
                raise EngineInputError(f"extra[{name!r}]: {exc}") from None
        else:
            try:
                arr = np.asarray(values, dtype=dtype).reshape(-1)
            except (TypeError, ValueError) as exc:
                raise EngineInputError(f"extra[{name!r}]: {exc}") from None
            if arr.shape != (n,):
                raise EngineInputError(f"extra[{name!r}]: {arr.shape[0]} values for {n} primitives")
        out[name] = arr
    return out


def group_by_shape(primitives: Sequence[Any]) -> dict[str, list[int]]:
    groups: dict[str, list[int]] = {s: [] for s in SHAPES}
    for i, p in enumerate(primitives):
        groups[shape_of(p)].append(i)
    return groups
