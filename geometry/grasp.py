"""Grasp points on primitives: where on its boundary a hand can take hold of it.

Kaiser et al. (Humanoids 2015), Sec. II-E, eq. 5: the inlier points of a primitive ψ are projected
onto its boundary ∂ψ and the convex hull of the projections gives sparse grasp-point candidates.
We work in a 2-D chart of each surface (the plane's own axes; a cylinder unrolled around its axis;
a sphere seen along the view direction), rasterise the inliers there, fill holes (shadows cast on a
table by the objects on it are not edges) and take the outer boundary of the occupied region:

- plane: the outline of the inlier region in its plane;
- cylinder: the two rim circles and the two generating lines at the edges of the arc the camera saw
  (rims only when the inliers go all round);
- sphere: the visible silhouette (and the cut edge of a partly seen cap).

Departure from eq. 5: the outline is the concave one (boundary cells of the occupancy raster), so
an L-shaped counter keeps its inner corner; the convex hull would bridge it with points in the air.
Candidates are then thinned to ``spacing_m`` (the rule file's ``grasp_spacing``, 5 cm by default).

Each grasp point is a hand pose ``T_world_hand``: its origin on the fitted surface, its z axis the
approach direction (against the outward surface normal: the palm faces the surface), its x axis in
the surface's tangent plane pointing out over the edge (the fingers reach over the boundary), y =
z × x. Quaternions are x, y, z, w (scipy's and Pinocchio's order).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy import ndimage
from scipy.spatial import cKDTree
from scipy.spatial.transform import Rotation

from ._types import Points, as_points, unit
from .primitives import Cylinder, Plane, Sphere

DEFAULT_SPACING_M = 0.05


@dataclass(frozen=True, slots=True)
class GraspPoints:
    """Grasp points of one primitive (M of them), world frame, metres.

    Attributes
    ----------
    positions : (M, 3) float64
        Points on the fitted surface, at the boundary of the inlier region.
    approaches : (M, 3) float64
        Unit approach directions (against the outward surface normal there).
    orientations : (M, 4) float64
        Hand orientation quaternions x, y, z, w: hand z = approach, hand x = outward along the
        surface over the boundary.
    """

    positions: np.ndarray
    approaches: np.ndarray
    orientations: np.ndarray

    def __len__(self) -> int:
        return int(self.positions.shape[0])

    def transforms(self) -> np.ndarray:
        """(M, 4, 4) hand poses ``T_world_hand``."""
        T = np.zeros((len(self), 4, 4))
        T[:, :3, :3] = Rotation.from_quat(self.orientations).as_matrix() if len(self) else 0.0
        T[:, :3, 3] = self.positions
        T[:, 3, 3] = 1.0
        return T

    def to_json(self) -> list[dict[str, list[float]]]:
        """``[{"position", "approach", "orientation"}, ...]`` as in ``afford.extract/1``."""
        return [
            {
                "position": [round(float(v), 6) for v in p],
                "approach": [round(float(v), 6) for v in a],
                "orientation": [round(float(v), 6) for v in q],
            }
            for p, a, q in zip(self.positions, self.approaches, self.orientations, strict=True)
        ]


def _empty() -> GraspPoints:
    return GraspPoints(np.zeros((0, 3)), np.zeros((0, 3)), np.zeros((0, 4)))


def _basis(n: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Two unit vectors completing ``n`` to a right-handed orthonormal frame."""
    a = np.array([1.0, 0.0, 0.0]) if abs(n[0]) < 0.9 else np.array([0.0, 1.0, 0.0])
    u = unit(np.cross(n, a))
    return u, np.cross(n, u)


class _Chart:
    """A 2-D parametrisation of a fitted surface: ``to_2d`` for points, ``to_3d`` back."""

    periodic_s: float | None = None  # period of the first coordinate, m (a closed cylinder)

    def to_2d(self, p: np.ndarray) -> np.ndarray:  # pragma: no cover - interface
        raise NotImplementedError

    def to_3d(self, uv: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
        """Points (M, 3), outward unit normals and the tangents along u and v (M, 3) each."""
        raise NotImplementedError  # pragma: no cover - interface


class _PlaneChart(_Chart):
    def __init__(self, plane: Plane) -> None:
        self.n = unit(plane.normal, name="plane normal")
        self.u = unit(plane.axes[0], name="plane axis")
        self.v = np.cross(self.n, self.u)
        c = np.asarray(plane.centroid, float)
        self.o = c - (self.n @ c + plane.offset) * self.n  # centroid on the plane

    def to_2d(self, p):
        d = p - self.o
        return np.column_stack([d @ self.u, d @ self.v])

    def to_3d(self, uv):
        m = len(uv)
        pts = self.o + uv[:, :1] * self.u + uv[:, 1:] * self.v
        return pts, np.tile(self.n, (m, 1)), np.tile(self.u, (m, 1)), np.tile(self.v, (m, 1))


class _CylinderChart(_Chart):
    """Unrolled cylinder: s = r·φ around the axis (φ = 0 at the middle of the seen arc), t along."""

    def __init__(self, cyl: Cylinder, points: np.ndarray) -> None:
        self.a = unit(cyl.axis, name="cylinder axis")
        self.c = np.asarray(cyl.center, float)
        self.r = float(cyl.radius)
        e1, e2 = _basis(self.a)
        d = points - self.c
        phi = np.arctan2(d @ e2, d @ e1)
        # rotate e1 onto the circular mean of the seen arc, so the arc does not wrap at ±π
        mean = np.arctan2(np.sin(phi).mean(), np.cos(phi).mean())
        self.e1 = np.cos(mean) * e1 + np.sin(mean) * e2
        self.e2 = np.cross(self.a, self.e1)
        self.periodic_s = 2 * np.pi * self.r

    def to_2d(self, p):
        d = p - self.c
        phi = np.arctan2(d @ self.e2, d @ self.e1)
        return np.column_stack([self.r * phi, d @ self.a])

    def to_3d(self, uv):
        phi = uv[:, 0] / self.r
        radial = np.cos(phi)[:, None] * self.e1 + np.sin(phi)[:, None] * self.e2
        tangent = -np.sin(phi)[:, None] * self.e1 + np.cos(phi)[:, None] * self.e2
        pts = self.c + self.r * radial + uv[:, 1:] * self.a
        return pts, radial, tangent, np.tile(self.a, (len(uv), 1))


class _SphereChart(_Chart):
    """Orthographic view of the sphere along the viewing direction (the visible hemisphere)."""

    def __init__(self, sph: Sphere, viewpoint: np.ndarray) -> None:
        self.c = np.asarray(sph.center, float)
        self.r = float(sph.radius)
        self.d = unit(self.c - viewpoint, name="view direction")  # from the viewer to the centre
        self.u, self.v = _basis(self.d)

    def to_2d(self, p):
        q = p - self.c
        return np.column_stack([q @ self.u, q @ self.v])

    def to_3d(self, uv):
        rho2 = (uv**2).sum(axis=1)
        scale = np.where(rho2 > self.r**2, self.r / np.sqrt(np.maximum(rho2, 1e-30)), 1.0)
        uv = uv * scale[:, None]  # beyond the silhouette (noise): onto the silhouette circle
        depth = np.sqrt(np.maximum(self.r**2 - (uv**2).sum(axis=1), 0.0))
        q = uv[:, :1] * self.u + uv[:, 1:] * self.v - depth[:, None] * self.d
        n = q / self.r
        tu = self.u - (n @ self.u)[:, None] * n
        tv = self.v - (n @ self.v)[:, None] * n
        return self.c + q, n, tu, tv


def _outline(
    uv: np.ndarray, *, cell_m: float, periodic_s: float | None
) -> tuple[np.ndarray, np.ndarray]:
    """Boundary samples of the region covered by ``uv``: (K, 2) points and (K, 2) outward units.

    One sample per boundary cell of the hole-filled occupancy raster: the inlier of that cell
    farthest along the outward direction (a projection onto ∂ψ that stays on measured surface).
    """
    lo = uv.min(axis=0) - 2 * cell_m
    ij = np.floor((uv - lo) / cell_m).astype(np.int64)
    shape = tuple(ij.max(axis=0) + 3)
    occ = np.zeros(shape, bool)
    occ[ij[:, 0], ij[:, 1]] = True
    if periodic_s is not None:  # seen all round: every angular bin of one cell holds an inlier
        nb = max(int(periodic_s // cell_m), 1)
        col = (np.floor((uv[:, 0] / periodic_s + 0.5) * nb) % nb).astype(np.int64)
        if np.unique(col).size == nb:  # the seam is no edge; only the rims bound the region
            return _rims(uv, col)
    # bridge single-cell gaps of a sparse raster before filling holes
    occ = ndimage.binary_closing(occ, structure=np.ones((3, 3), bool)) | occ
    filled = ndimage.binary_fill_holes(occ)
    edge = filled & ~ndimage.binary_erosion(filled, structure=np.ones((3, 3), bool))
    smooth = ndimage.gaussian_filter(filled.astype(float), sigma=2.0)
    gu, gv = np.gradient(smooth)
    out = -np.column_stack([gu[ij[:, 0], ij[:, 1]], gv[ij[:, 0], ij[:, 1]]])
    on_edge = edge[ij[:, 0], ij[:, 1]]
    norm = np.linalg.norm(out, axis=1)
    keep = on_edge & (norm > 1e-9)
    if not keep.any():
        return np.zeros((0, 2)), np.zeros((0, 2))
    idx = np.flatnonzero(keep)
    out = out[idx] / norm[idx, None]
    reach = (uv[idx] * out).sum(axis=1)
    cell = np.ravel_multi_index(ij[idx].T, shape)
    order = np.lexsort((-reach, cell))  # per cell, the most outward inlier first
    first = np.ones(len(order), bool)
    first[1:] = cell[order][1:] != cell[order][:-1]
    pick = order[first]
    return uv[idx[pick]], out[pick]


def _rims(uv: np.ndarray, col: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """Rim samples of a cylinder seen all round: per angular bin, the lowest and highest inlier
    along the axis, outward along -axis and +axis."""
    order = np.lexsort((uv[:, 1], col))
    c = col[order]
    first = np.flatnonzero(np.r_[True, c[1:] != c[:-1]])
    last = np.r_[first[1:] - 1, len(order) - 1]
    lo, hi = order[first], order[last]
    out = np.zeros((len(lo) + len(hi), 2))
    out[: len(lo), 1], out[len(lo) :, 1] = -1.0, 1.0
    return np.vstack([uv[lo], uv[hi]]), out


def _thin(points: np.ndarray, spacing_m: float) -> np.ndarray:
    """Indices of a greedy subset of ``points`` whose pairwise distances are ≥ ``spacing_m``."""
    tree = cKDTree(points)
    alive = np.ones(len(points), bool)
    kept = []
    for i in range(len(points)):
        if alive[i]:
            kept.append(i)
            alive[tree.query_ball_point(points[i], spacing_m * (1 - 1e-9))] = False
    return np.asarray(kept, dtype=np.intp)


def _median_spacing(uv: np.ndarray, rng: np.random.Generator) -> float:
    sub = uv if len(uv) <= 2000 else uv[rng.choice(len(uv), 2000, replace=False)]
    d, _ = cKDTree(uv).query(sub, k=2)
    return float(np.median(d[:, 1]))


def grasp_points(
    primitive: Plane | Cylinder | Sphere,
    points: Points,
    *,
    spacing_m: float = DEFAULT_SPACING_M,
    viewpoint: np.ndarray | None = None,
    cell_m: float | None = None,
) -> GraspPoints:
    """Grasp points on the boundary of one primitive (Kaiser et al. 2015, Sec. II-E, eq. 5).

    Parameters
    ----------
    primitive : Plane, Cylinder or Sphere
        The fitted primitive (world frame, metres).
    points : (K, 3) float64
        Its inlier points (for example ``scene.points[extraction.labels == primitive.id]``).
    spacing_m : float, > 0
        Smallest distance between two grasp points, metres (the robot block's
        ``grasp_spacing``).
    viewpoint : (3,) float, optional
        Sensor position; needed for a sphere's silhouette (default: 1.5 m along the direction
        from the centre to the inliers' mean, i.e. the side that was seen).
    cell_m : float, optional
        Raster cell of the outline, metres; default 2.5 × the inliers' median spacing, clipped
        to [5 mm, spacing_m / 2].

    Returns
    -------
    GraspPoints
        Possibly empty (fewer than 3 inliers).
    """
    if not spacing_m > 0:
        raise ValueError(f"spacing_m must be > 0, got {spacing_m}")
    points = as_points(points, name="points", allow_empty=True)
    if len(points) < 3:
        return _empty()
    if isinstance(primitive, Plane):
        chart: _Chart = _PlaneChart(primitive)
    elif isinstance(primitive, Cylinder):
        chart = _CylinderChart(primitive, points)
    elif isinstance(primitive, Sphere):
        c = np.asarray(primitive.center, float)
        if viewpoint is None:
            side = points.mean(axis=0) - c
            nrm = np.linalg.norm(side)
            side = side / nrm if nrm > 1e-9 else np.array([0.0, 0.0, 1.0])
            viewpoint = c + 1.5 * side
        chart = _SphereChart(primitive, np.asarray(viewpoint, float).reshape(3))
    else:
        raise TypeError(f"no grasp points for {type(primitive).__name__}")
    uv = chart.to_2d(points)
    if cell_m is None:
        med = _median_spacing(uv, np.random.default_rng(0))
        cell_m = float(np.clip(2.5 * med, 0.005, max(spacing_m / 2, 0.005)))
    edge_uv, out_uv = _outline(uv, cell_m=cell_m, periodic_s=chart.periodic_s)
    if len(edge_uv) == 0:
        return _empty()
    pos, n, tu, tv = chart.to_3d(edge_uv)
    keep = _thin(pos, spacing_m)
    pos, n, tu, tv, out_uv = pos[keep], n[keep], tu[keep], tv[keep], out_uv[keep]
    z = -n
    x = out_uv[:, :1] * tu + out_uv[:, 1:] * tv
    x -= (x * z).sum(axis=1)[:, None] * z
    bad = np.linalg.norm(x, axis=1) < 1e-9
    x[bad] = tu[bad]
    x /= np.linalg.norm(x, axis=1)[:, None]
    y = np.cross(z, x)
    R = np.stack([x, y, z], axis=2)  # columns: hand axes in the world frame
    quat = Rotation.from_matrix(R).as_quat()
    return GraspPoints(pos, z, quat)


__all__ = ["DEFAULT_SPACING_M", "GraspPoints", "grasp_points"]
