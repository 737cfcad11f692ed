"""A synthetic table-top depth frame: table, two boxes and a cylinder, Kinect-like noise.

Ray-cast from a pinhole camera (occlusion is real), depth noise axial sigma
0.0012 + 0.0019 (z - 0.4)^2 m and disparity quantisation z^2 / 315 m (perception-lessons.md),
background rays are NaN rows.
"""

from __future__ import annotations

import numpy as np

TABLE, BOX_A, BOX_B, CYL = 0, 1, 2, 3


def _ray_box(o, d, centre, half, yaw):
    """Entry distance of rays (o + t d) into a z-yawed box, inf when missed."""
    c, s = np.cos(yaw), np.sin(yaw)
    r = np.array([[c, s, 0.0], [-s, c, 0.0], [0.0, 0.0, 1.0]])  # world -> box
    lo = (o - centre) @ r.T
    ld = d @ r.T
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (-half - lo) / ld
        t2 = (half - lo) / ld
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    hit = (tmax >= tmin) & (tmin > 0)
    return np.where(hit, tmin, np.inf)


def _ray_cylinder(o, d, base, radius, height):
    """Entry distance into a vertical cylinder (side or top), inf when missed."""
    p = o[:2] - base[:2]
    a = (d[:, :2] ** 2).sum(1)
    b = 2 * d[:, :2] @ p
    cc = p @ p - radius**2
    disc = b**2 - 4 * a * cc
    with np.errstate(invalid="ignore"):
        t_side = (-b - np.sqrt(disc)) / (2 * a)
    z_side = o[2] + t_side * d[:, 2]
    side_ok = (disc >= 0) & (t_side > 0) & (z_side >= base[2]) & (z_side <= base[2] + height)
    with np.errstate(divide="ignore"):
        t_top = (base[2] + height - o[2]) / d[:, 2]
    q = o[None, :2] + t_top[:, None] * d[:, :2] - base[:2]
    top_ok = (t_top > 0) & ((q**2).sum(1) <= radius**2)
    return np.minimum(np.where(side_ok, t_side, np.inf), np.where(top_ok, t_top, np.inf))


def make_table_scene(seed: int = 0, width: int = 480, height: int = 360):
    """(points (N, 3) with NaN rows, gt (N,) with -1 on NaN rows, camera origin (3,))."""
    rng = np.random.default_rng(seed)
    cam = np.array([0.0, -0.85, 0.75])
    target = np.array([0.0, 0.05, 0.05])
    fwd = (target - cam) / np.linalg.norm(target - cam)
    right = np.cross(fwd, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    down = np.cross(fwd, right)
    f = 0.82 * width  # ~ Kinect's 58 deg horizontal field of view
    u, v = np.meshgrid(np.arange(width) - width / 2 + 0.5, np.arange(height) - height / 2 + 0.5)
    d = fwd + (u.reshape(-1, 1) * right + v.reshape(-1, 1) * down) / f
    d /= np.linalg.norm(d, axis=1, keepdims=True)
    with np.errstate(divide="ignore"):
        t_table = -cam[2] / d[:, 2]
    hit_xy = cam[None, :2] + t_table[:, None] * d[:, :2]
    on_table = (t_table > 0) & (np.abs(hit_xy[:, 0]) < 0.6) & (np.abs(hit_xy[:, 1]) < 0.45)
    ts = np.stack(
        [
            np.where(on_table, t_table, np.inf),
            _ray_box(cam, d, np.array([-0.25, 0.05, 0.07]), np.array([0.08, 0.06, 0.07]), 0.3),
            _ray_box(cam, d, np.array([0.02, 0.2, 0.05]), np.array([0.05, 0.1, 0.05]), -0.2),
            _ray_cylinder(cam, d, np.array([0.25, -0.05, 0.0]), 0.045, 0.15),
        ],
        axis=1,
    )
    gt = np.argmin(ts, axis=1)
    t = ts[np.arange(len(ts)), gt]
    hit = np.isfinite(t)
    z = np.where(hit, t, 1.0) * (d @ fwd)  # depth along the optical axis
    sigma = 0.0012 + 0.0019 * (z - 0.4) ** 2
    zn = z + sigma * rng.standard_normal(len(z))
    zn = 315.0 / np.round(315.0 / zn)  # disparity in 1/8 px, baseline 7.5 cm, f = 525 px
    pts = cam + d * (zn / (d @ fwd))[:, None]
    pts[~hit] = np.nan
    gt = np.where(hit, gt, -1)
    return pts, gt, cam
