"""Convex hull of points in the plane (Andrew's monotone chain), as half-plane equations.

A. M. Andrew, "Another efficient algorithm for convex hulls in two dimensions", Information
Processing Letters 9(5), 1979. Returns what ``scipy.spatial.ConvexHull(xy).equations`` holds
(one row ``[nx, ny, offset]`` per edge, unit outward normal, ``n·x + offset <= 0`` inside),
so that the attachment step does not import scipy.spatial (Qhull, ~0.4 s of a fresh process)
for its support polygons. Departure: Qhull's ``QJ`` joggles the input; here a degenerate
(collinear) set is the segment it spans, bounded by four half-planes, exactly.
"""

from __future__ import annotations

import numpy as np


def _turn(o: tuple, a: tuple, b: tuple) -> float:
    """Twice the signed area of the triangle ``o``, ``a``, ``b`` (> 0: a left turn)."""
    return (a[0] - o[0]) * (b[1] - o[1]) - (a[1] - o[1]) * (b[0] - o[0])


def _chain(pts: list) -> list:
    """The monotone chain of ``pts`` (sorted), right turns and collinear points popped."""
    out: list = []
    for p in pts:
        while len(out) >= 2 and _turn(out[-2], out[-1], p) <= 0:
            out.pop()
        out.append(p)
    return out


def hull_vertices(xy: np.ndarray) -> np.ndarray:
    """(V, 2) vertices of the convex hull of ``xy`` (N, 2), counter-clockwise, collinear points
    left out; a single point or a segment's two ends when the points span no area."""
    pts = np.unique(np.asarray(xy, dtype=np.float64).reshape(-1, 2), axis=0)  # sorted by x, y
    if len(pts) <= 2:
        return pts
    rows = [tuple(p) for p in pts.tolist()]  # Python floats: the loop is scalar
    lower, upper = _chain(rows), _chain(rows[::-1])
    return np.array(lower[:-1] + upper[:-1], dtype=np.float64).reshape(-1, 2)


def hull_equations(xy: np.ndarray) -> np.ndarray | None:
    """(F, 3) half-planes ``[nx, ny, offset]`` of the hull of ``xy``: unit outward normals,
    ``n·x + offset <= 0`` for the points inside; None when all points coincide."""
    v = hull_vertices(xy)
    if len(v) < 2:
        return None
    if len(v) == 2:  # a segment: its two sides and its two ends
        d = (v[1] - v[0]) / np.linalg.norm(v[1] - v[0])
        n = np.array([-d[1], d[0]])
        normals = np.array([n, -n, d, -d])
        anchors = np.array([v[0], v[0], v[1], v[0]])
    else:
        edge = np.roll(v, -1, axis=0) - v
        normals = np.column_stack([edge[:, 1], -edge[:, 0]])  # outward for counter-clockwise
        normals /= np.linalg.norm(normals, axis=1, keepdims=True)
        anchors = v
    return np.column_stack([normals, -np.einsum("ij,ij->i", normals, anchors)])
