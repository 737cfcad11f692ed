"""Derived properties of fitted primitives (area, extent, length, height), in SI units."""

from __future__ import annotations

import numpy as np

from ._spread_kernels import percentile_pair, rectangle_best
from .fit import ransac
from .primitives import Cylinder, Plane, Sphere
from .voxel import column_max, column_min

#: Cell of the occupancy raster that measures a plane's area, m.
AREA_CELL_M = 0.02


def _vec(v) -> tuple[float, float, float]:
    return (float(v[0]), float(v[1]), float(v[2]))


def plane_region(
    points: np.ndarray, normal: np.ndarray, centre: np.ndarray | None = None
) -> tuple[float, tuple, tuple]:
    """Area (m²) of the occupied region of ``points`` on a plane, its extents and axes
    (``centre``: ``points.mean(axis=0)`` when the caller has it).

    The area counts occupied cells of a 2 cm raster in the plane after a one-cell closing, so
    it measures the surface seen (holes of the size of a cell are closed), not a bounding box.
    """
    centre = points.mean(axis=0) if centre is None else centre
    q = points - centre
    q -= np.outer(q @ normal, normal)
    _, _, vt = np.linalg.svd(q[:: max(1, len(q) // 20000)], full_matrices=False)
    a1 = _rectangle_axis(q[:: max(1, len(q) // 4000)], vt[0], _cross(normal, vt[0]))
    a2 = _cross(normal, a1)
    uv = np.stack([q @ a1, q @ a2], axis=1)
    lo, hi = _percentiles(uv[:: max(1, len(uv) // 50000)].T, SPREAD_PERCENT)
    extent = (float(hi[0] - lo[0]), float(hi[1] - lo[1]))
    cells = np.floor((uv - column_min(uv)) / AREA_CELL_M).astype(np.int64)
    shape = column_max(cells) + 3
    grid = np.zeros(shape, dtype=bool)
    grid[cells[:, 0] + 1, cells[:, 1] + 1] = True
    grid = _close_3x3(grid)
    area = float(grid.sum()) * AREA_CELL_M**2
    if extent[1] > extent[0]:
        extent, (a1, a2) = (extent[1], extent[0]), (a2, a1)
    return area, extent, (_vec(a1), _vec(a2))


def _cross(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    """``np.cross`` of two 3-vectors, in the same products and differences (its overhead is
    ~20 µs a call)."""
    a0, a1, a2 = (float(x) for x in a)
    b0, b1, b2 = (float(x) for x in b)
    return np.array([a1 * b2 - a2 * b1, a2 * b0 - a0 * b2, a0 * b1 - a1 * b0])


def _close_3x3(grid: np.ndarray) -> np.ndarray:
    """Binary closing by a full 3×3 square, outside the grid empty: ``scipy.ndimage.
    binary_closing(grid, structure=np.ones((3, 3)))`` in shifted ORs and ANDs, so that the
    frame path does not import scipy.ndimage (0.3 s of start-up) for one closing. The square
    is separable: a dilation (erosion) along the rows, then the columns, outside empty."""

    def along(g: np.ndarray, axis: int, op) -> np.ndarray:
        out = g.copy()
        pad = np.zeros_like(g[:1] if axis == 0 else g[:, :1])
        lo = np.concatenate([pad, g[:-1]] if axis == 0 else [pad, g[:, :-1]], axis=axis)
        hi = np.concatenate([g[1:], pad] if axis == 0 else [g[:, 1:], pad], axis=axis)
        op(out, lo, out=out)
        op(out, hi, out=out)
        return out

    dilated = along(along(grid, 0, np.logical_or), 1, np.logical_or)
    return along(along(dilated, 0, np.logical_and), 1, np.logical_and)


def _rectangle_axis(q: np.ndarray, e1: np.ndarray, e2: np.ndarray) -> np.ndarray:
    """In-plane direction of the smallest (0.5-99.5 % point spread) bounding rectangle.

    The principal axis of a square door or table top is arbitrary (the spread is the same in
    every direction), and extents measured along a diagonal overstate its size by up to 41 %;
    the tightest rectangle finds its sides. Searched in 2° steps, then 0.25° round the best;
    the spreads by the compiled ``rectangle_best`` (`afford.geometry._spread_kernels`, heap
    selection of the tails), else by `_spreads`: both the same values as ``np.percentile``.
    """
    u, v = q @ e1, q @ e2
    ranks = _ranks(len(u), SPREAD_PERCENT) if u.dtype == v.dtype == np.float64 else None

    def best(angles: np.ndarray) -> float:
        c, s = np.cos(angles), np.sin(angles)
        if ranks is not None:  # compiled: no (angles, points) projections materialised
            lo, hi, g_lo, g_hi = ranks
            return float(angles[rectangle_best(u, v, c, s, lo, hi, g_lo, g_hi)])
        a = c[:, None] * u + s[:, None] * v
        b = -s[:, None] * u + c[:, None] * v
        span_a = _spreads(a, SPREAD_PERCENT)
        span_b = _spreads(b, SPREAD_PERCENT)
        return float(angles[np.argmin(span_a * span_b)])

    theta = best(np.deg2rad(np.arange(0.0, 90.0, 2.0)))
    theta = best(theta + np.deg2rad(np.arange(-2.0, 2.01, 0.25)))
    return np.cos(theta) * e1 + np.sin(theta) * e2


#: The percentiles whose difference is a plane's spread along a direction (`_rectangle_axis`).
SPREAD_PERCENT = (0.5, 99.5)

#: Rows shorter than this take ``np.percentile`` outright (the candidate search would not pay).
_SPREAD_DIRECT = 400


def _ranks(n: int, percent: tuple[float, float]) -> tuple[int, int, float, float] | None:
    """numpy's linear method for ``percent`` of ``n`` values: the ranks below the two virtual
    indices and their weights, as `afford.geometry._spread_kernels` takes them; None when a
    rank's upper neighbour would be clipped (fewer than 2 values)."""
    if n < 2:
        return None
    qs = np.true_divide(np.asarray(percent, dtype=np.float64), 100)
    virtual = (n - 1) * qs
    prev = np.floor(virtual)
    gamma = virtual - prev
    lo, hi = int(prev[0]), int(prev[1])
    if not 0 <= lo <= hi <= n - 2:
        return None
    return lo, hi, float(gamma[0]), float(gamma[1])


def _spreads(a: np.ndarray, percent: tuple[float, float]) -> np.ndarray:
    """(R,) ``np.diff(np.percentile(a, percent, axis=1), axis=0)[0]`` of an (R, n) array, to
    the last bit (`_percentiles`)."""
    low, high = _percentiles(a, percent)
    return high - low


def _percentiles(a: np.ndarray, percent: tuple[float, float]) -> tuple[np.ndarray, np.ndarray]:
    """(R,) each, ``np.percentile(a, percent, axis=1)`` of an (R, n) array (a low and a high
    percentile), to the last bit, partitioning only the values that can be one of the order
    statistics the two percentiles interpolate: per row those at or below the (k+1)-th
    smallest of its every 8th value (the full row holds at least k+1 values at or below it, so
    its k+1 smallest are among them), and likewise at the top (the lowest of ``-a``, negation
    being exact). The values found are interpolated as numpy's linear method does (`_lerp`)."""
    n = a.shape[1]
    ranks = _ranks(n, percent)
    if ranks is not None and len(a) <= 2 and a.dtype == np.float64:  # compiled, row by row
        pairs = [percentile_pair(np.ascontiguousarray(row), *ranks) for row in a]
        return np.array([p[0] for p in pairs]), np.array([p[1] for p in pairs])
    qs = np.true_divide(np.asarray(percent, dtype=np.float64), 100)
    virtual = (n - 1) * qs  # numpy's linear method: its index, neighbours and weight
    prev = np.floor(virtual)
    gamma = virtual - prev
    lo, hi = int(prev[0]), int(prev[1])
    sub = a[:, ::8]
    m = sub.shape[1]
    top = n - 1 - hi  # rank in -a of the row's rank hi
    if n < _SPREAD_DIRECT or top < 1 or lo + 2 > m or top + 1 > m:
        low_v, high_v = np.percentile(a, percent, axis=1)
        return low_v, high_v
    cut = np.partition(sub, [lo + 1, m - 1 - top], axis=1)
    low = _lowest(a, cut[:, lo + 1 : lo + 2], lo + 1)  # ranks lo, lo + 1
    high = _lowest(-a, -cut[:, m - 1 - top : m - top], top)  # ranks hi + 1, hi (negated)
    return _lerp(low[:, 0], low[:, 1], gamma[0]), _lerp(-high[:, 1], -high[:, 0], gamma[1])


def _lowest(a: np.ndarray, bound: np.ndarray, k: int) -> np.ndarray:
    """(R, 2) the values of rank k-1 and k (increasing) of each row of ``a``, all of whose
    k+1 smallest values are at most ``bound`` (R, 1): only those are partitioned."""
    mask = a <= bound
    vals = a[mask]
    count = mask.sum(axis=1)
    rows = np.repeat(np.arange(len(a)), count)
    packed = np.full((len(a), int(count.max())), np.inf)
    packed[rows, np.arange(len(vals)) - (np.cumsum(count) - count)[rows]] = vals
    packed.partition([k - 1, k], axis=1)
    return packed[:, k - 1 : k + 1]


def _lerp(a: np.ndarray, b: np.ndarray, t: float) -> np.ndarray:
    """numpy's linear interpolation of percentiles (``numpy.lib._function_base_impl._lerp``):
    ``a + (b - a) t``, from ``b`` for ``t >= 0.5``."""
    diff = b - a
    return b - diff * (1 - t) if t >= 0.5 else a + diff * t


def floor_height(found, raw: np.ndarray, up: np.ndarray) -> float:
    """Height along ``up`` of the floor: the lowest large plane facing up, else a low percentile."""
    best = None
    for f in found:
        if f.shape != "plane" or len(f.raw) < 200:
            continue
        n = f.params["normal"]
        if abs(n @ up) < np.cos(np.deg2rad(10)):
            continue
        pts = np.take(raw, f.raw, axis=0)  # gathered once (np.take: faster on rows)
        h = float(np.median(pts @ up, overwrite_input=True))
        if best is None or h < best:
            # a floor must be large: more than 0.7 m across (one horizontal direction)
            if np.ptp(pts @ np.cross(up, [1.0, 0, 0] if abs(up[0]) < 0.9 else [0, 1.0, 0])) > 0.7:
                best = h
    if best is not None:
        return best
    return float(np.percentile(raw @ up, 1.0))


def _nearest_camera(cams: np.ndarray, probe: np.ndarray) -> np.ndarray:
    """(P, 3) the sensor of ``cams`` nearest each of ``probe``; scipy's KD-tree is imported only
    for several sensors (one organised frame has one)."""
    if len(cams) == 1:
        return np.repeat(cams[:1], len(probe), axis=0)
    from scipy.spatial import cKDTree

    return cams[cKDTree(cams).query(probe)[1]]


def _camera_distance(cams: np.ndarray, point: np.ndarray, known: bool) -> float:
    """Distance to the nearest sensor, m; NaN when the sensor positions are unknown."""
    return float(np.min(np.linalg.norm(cams - point, axis=1))) if known else float("nan")


def build_primitive(
    pid, shape, params, points, *, up, cams, floor, seed, segment, eps, cams_known=True
):
    """The typed primitive for fitted ``params`` and its inlier ``points`` (raw, metres)."""
    rms = float(np.sqrt(np.mean(ransac.distance(shape, params, points) ** 2)))
    common = {
        "id": pid,
        "n_points": len(points),
        "rms": rms,
        "seed": int(seed),
        "segment": int(segment),
    }
    if shape == "plane":
        normal = np.asarray(params["normal"], dtype=np.float64)
        centroid = points.mean(axis=0)
        # orient towards the free side: the side the sensors saw the points from
        probe = points[:: max(1, len(points) // 20000)]
        near = _nearest_camera(cams, probe)
        if np.mean(np.sign((near - probe) @ normal)) < 0:
            normal = -normal
        offset = float(-normal @ centroid)
        area, extent, axes = plane_region(points, normal, centroid)
        rise = points[:: max(1, len(points) // 50000)] @ up - floor
        low, high = (float(v[0]) for v in _percentiles(rise[None], SPREAD_PERCENT))
        return Plane(
            **common,
            normal=_vec(normal),
            offset=offset,
            centroid=_vec(centroid),
            area=area,
            extent=extent,
            axes=axes,
            top_height=float(high),
            bottom_height=float(low),
            height=float(centroid @ up - floor),
            camera_distance=_camera_distance(cams, centroid, cams_known),
        )
    if shape == "cylinder":
        axis = np.asarray(params["axis"], dtype=np.float64)
        if axis @ up < 0 or (abs(axis @ up) < 1e-9 and axis[np.argmax(np.abs(axis))] < 0):
            axis = -axis
        along = (points - params["axis_point"]) @ axis
        lo, hi = (float(v[0]) for v in _percentiles(along[None], SPREAD_PERCENT))
        center = params["axis_point"] + 0.5 * (lo + hi) * axis
        return Cylinder(
            **common,
            axis=_vec(axis),
            center=_vec(center),
            radius=float(params["radius"]),
            length=float(hi - lo),
            height=float(center @ up - floor),
            camera_distance=_camera_distance(cams, center, cams_known),
        )
    center = np.asarray(params["center"], dtype=np.float64)
    return Sphere(
        **common,
        center=_vec(center),
        radius=float(params["radius"]),
        height=float(center @ up - floor),
        camera_distance=_camera_distance(cams, center, cams_known),
    )
