"""Exact, vectorised ray intersection with the pieces synthetic scenes are built from.

Every piece answers two questions for a bundle of rays ``x(t) = origin + t * D[:, i]``: the
smallest positive ``t`` at which ray ``i`` meets it (``inf`` when it does not), and the unit surface
normal at given points on it. Rays are stored as a (3, M) array (``n @ D`` is a fast contiguous
pass) and need not be unit length: the generator passes camera rays whose optical-axis component
is 1, so ``t`` is the depth ``z`` of the hit in the camera frame.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt

from .._types import Points, Vec3, unit

_EPS_T = 1e-6

FloatArray = npt.NDArray[np.float64]


def _box_corners(lo: Vec3, hi: Vec3) -> Points:
    """The 8 corners of the axis-aligned box ``[lo, hi]``."""
    sel = np.array([[i >> 2 & 1, i >> 1 & 1, i & 1] for i in range(8)], dtype=bool)
    return np.where(sel, hi, lo)


@dataclass(frozen=True)
class Rect:
    """A bounded planar rectangle, hit from either side.

    Attributes
    ----------
    center : (3,) float64
        Centre of the rectangle, m.
    normal : (3,) float64
        Unit normal towards the free side (the side a sensor can see).
    u, v : (3,) float64
        Orthonormal in-plane axes (``v = normal x u``).
    half_u_m, half_v_m : float
        Half side lengths along ``u`` and ``v``, m.
    """

    center: Vec3
    normal: Vec3
    u: Vec3
    v: Vec3
    half_u_m: float
    half_v_m: float

    @property
    def area_m2(self) -> float:
        """Area of the rectangle, m²."""
        return 4.0 * self.half_u_m * self.half_v_m

    def corners(self) -> Points:
        """The four corners, (4, 3), m."""
        s = np.array([[-1, -1], [1, -1], [1, 1], [-1, 1]], dtype=np.float64)
        return self.center + s[:, :1] * self.half_u_m * self.u + s[:, 1:] * self.half_v_m * self.v

    def intersect(self, origin: Vec3, rays: Points) -> FloatArray:
        """Ray parameter of the hit for each of the (3, M) ``rays``, ``inf`` for a miss, (M,)."""
        denom = self.normal @ rays
        w = self.center - origin
        with np.errstate(divide="ignore", invalid="ignore"):
            t = float(w @ self.normal) / denom
        a = float((origin - self.center) @ self.u) + t * (self.u @ rays)
        b = float((origin - self.center) @ self.v) + t * (self.v @ rays)
        ok = (t > _EPS_T) & (np.abs(a) <= self.half_u_m) & (np.abs(b) <= self.half_v_m)
        return np.where(ok, t, np.inf)

    def bounds(self) -> Points:
        """Points whose convex hull contains the piece, (K, 3)."""
        return self.corners()

    def normals_at(self, points: Points) -> Points:
        """Unit normals at ``points`` on the rectangle, (K, 3)."""
        return np.broadcast_to(self.normal, points.shape)


@dataclass(frozen=True)
class Tube:
    """The lateral surface of a finite cylinder (no caps), hit from outside or inside.

    An open tube is what a mug, a pipe or a rail looks like to a depth camera: looking into an
    open end shows the inside wall, which lies on the same cylinder. Optional half-space clips
    ``clip_normal · x + clip_offset >= 0`` cut the surface (a half-cylinder tunnel wall).

    Attributes
    ----------
    start : (3,) float64
        Axis point at one end, m.
    axis : (3,) float64
        Unit axis direction, from ``start`` to the other end.
    length_m, radius_m : float
        Length along the axis and radius, m.
    clips : tuple of ((3,) float64, float)
        Half-spaces the visible surface is restricted to.
    """

    start: Vec3
    axis: Vec3
    length_m: float
    radius_m: float
    clips: tuple[tuple[Vec3, float], ...] = ()

    def intersect(self, origin: Vec3, rays: Points) -> FloatArray:
        """Ray parameter of the first hit of each of the (3, M) ``rays``, ``inf`` if none, (M,)."""
        w = origin - self.start
        wa = float(w @ self.axis)
        da = self.axis @ rays
        a = np.einsum("ij,ij->j", rays, rays) - da * da
        b = 2.0 * (w @ rays - da * wa)
        c = float(w @ w) - wa * wa - self.radius_m**2
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        with np.errstate(divide="ignore", invalid="ignore"):
            t1 = (-b - sq) / (2.0 * a)
            t2 = (-b + sq) / (2.0 * a)
        hit = (disc >= 0.0) & (a > 1e-12)
        best = np.full(rays.shape[1], np.inf)
        for t in (t2, t1):  # t1 last so that it wins where both roots are valid
            s = wa + t * da
            ok = hit & (t > _EPS_T) & (s >= 0.0) & (s <= self.length_m)
            for n_c, d_c in self.clips:
                ok &= float(n_c @ origin) + d_c + t * (n_c @ rays) >= 0.0
            best = np.where(ok, t, best)
        return best

    def bounds(self) -> Points:
        """Corners of an axis-aligned box containing the piece, (8, 3)."""
        ends = np.stack([self.start, self.start + self.length_m * self.axis])
        return _box_corners(ends.min(0) - self.radius_m, ends.max(0) + self.radius_m)

    def normals_at(self, points: Points) -> Points:
        """Unit outward radial normals at ``points`` on the surface, (K, 3)."""
        q = points - self.start
        radial = q - np.outer(q @ self.axis, self.axis)
        return radial / np.linalg.norm(radial, axis=1, keepdims=True).clip(1e-12)


@dataclass(frozen=True)
class Ball:
    """A full sphere, hit from outside."""

    center: Vec3
    radius_m: float

    def intersect(self, origin: Vec3, rays: Points) -> FloatArray:
        """Ray parameter of the first hit of each of the (3, M) ``rays``, ``inf`` if none, (M,)."""
        w = origin - self.center
        a = np.einsum("ij,ij->j", rays, rays)
        b = 2.0 * (w @ rays)
        c = float(w @ w) - self.radius_m**2
        disc = b * b - 4.0 * a * c
        sq = np.sqrt(np.maximum(disc, 0.0))
        t1 = (-b - sq) / (2.0 * a)
        t2 = (-b + sq) / (2.0 * a)
        t = np.where(t1 > _EPS_T, t1, t2)
        return np.where((disc >= 0.0) & (t > _EPS_T), t, np.inf)

    def bounds(self) -> Points:
        """Corners of the axis-aligned box around the sphere, (8, 3)."""
        return _box_corners(self.center - self.radius_m, self.center + self.radius_m)

    def normals_at(self, points: Points) -> Points:
        """Unit outward normals at ``points`` on the sphere, (K, 3)."""
        q = points - self.center
        return q / np.linalg.norm(q, axis=1, keepdims=True).clip(1e-12)


Piece = Rect | Tube | Ball


def make_rect(
    center: npt.ArrayLike, normal: npt.ArrayLike, u: npt.ArrayLike, size_u_m: float, size_v_m: float
) -> Rect:
    """A rectangle of ``size_u_m x size_v_m`` centred at ``center``; ``u`` is made orthogonal."""
    n = unit(normal, name="normal")
    uu = np.asarray(u, dtype=np.float64)
    uu = unit(uu - (uu @ n) * n, name="u")
    v = np.cross(n, uu)
    return Rect(
        np.asarray(center, dtype=np.float64), n, uu, v, 0.5 * float(size_u_m), 0.5 * float(size_v_m)
    )


def make_tube(
    start: npt.ArrayLike,
    end: npt.ArrayLike,
    radius_m: float,
    clips: tuple[tuple[npt.ArrayLike, float], ...] = (),
) -> Tube:
    """An open cylinder from ``start`` to ``end`` (axis points, m) of radius ``radius_m``."""
    p0 = np.asarray(start, dtype=np.float64)
    p1 = np.asarray(end, dtype=np.float64)
    length = float(np.linalg.norm(p1 - p0))
    cl = tuple((unit(n, name="clip normal"), float(d)) for n, d in clips)
    return Tube(p0, unit(p1 - p0, name="axis"), length, float(radius_m), cl)


def make_ball(center: npt.ArrayLike, radius_m: float) -> Ball:
    """A sphere of radius ``radius_m`` centred at ``center`` (m)."""
    return Ball(np.asarray(center, dtype=np.float64), float(radius_m))
