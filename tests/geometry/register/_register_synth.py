"""A tiny analytic depth renderer for registration tests: a furnished box room, no data files."""

from __future__ import annotations

import numpy as np
from afford.geometry.io import Intrinsics

# axis-aligned boxes (lo, hi) in world metres; the camera looks from inside the big one
ROOM = (np.array([-2.5, -1.2, -1.0]), np.array([2.5, 1.3, 3.6]))
BOXES = [
    (np.array([-1.0, 0.5, 2.0]), np.array([0.2, 1.3, 2.8])),  # table-like block on the floor
    (np.array([0.8, -0.4, 2.6]), np.array([1.6, 1.3, 3.3])),  # cabinet
    (np.array([-2.5, -0.2, 1.0]), np.array([-1.9, 0.4, 3.3])),  # shelf on the left wall
    (np.array([-0.3, 0.2, 1.2]), np.array([0.1, 0.5, 1.6])),  # small box
]

CAMERA = Intrinsics(fx=290.0, fy=290.0, cx=159.5, cy=119.5, width=320, height=240)


def _slab(o, d, lo, hi, inside: bool):
    with np.errstate(divide="ignore", invalid="ignore"):
        t1 = (lo - o) / d
        t2 = (hi - o) / d
    tmin = np.nanmax(np.minimum(t1, t2), axis=1)
    tmax = np.nanmin(np.maximum(t1, t2), axis=1)
    if inside:  # exit distance of the room
        return tmax
    t = np.where((tmax >= tmin) & (tmin > 0), tmin, np.inf)
    return t


def render(T_world_camera: np.ndarray, *, noise_m: float = 0.001, rng=0) -> np.ndarray:
    """Depth image (H, W) float32 metres (NaN beyond 5 m) seen from a camera-to-world pose."""
    rng = np.random.default_rng(rng)
    cam = CAMERA
    u, v = np.meshgrid(np.arange(cam.width), np.arange(cam.height))
    rays_c = np.stack([(u - cam.cx) / cam.fx, (v - cam.cy) / cam.fy, np.ones_like(u, float)], -1)
    rays_c = rays_c.reshape(-1, 3)
    R, o = T_world_camera[:3, :3], T_world_camera[:3, 3]
    d = rays_c @ R.T
    o = np.broadcast_to(o, d.shape)
    t = _slab(o, d, *ROOM, inside=True)
    for lo, hi in BOXES:
        t = np.minimum(t, _slab(o, d, lo, hi, inside=False))
    z = t  # rays have unit z in the camera frame, so t is the depth
    z = z + rng.normal(0.0, noise_m, z.shape) * z**2
    z[(z > 5.0) | ~np.isfinite(z)] = np.nan
    return z.reshape(cam.height, cam.width).astype(np.float32)


def trajectory(n: int, *, step_m: float = 0.01, step_deg: float = 0.6) -> np.ndarray:
    """n camera-to-world poses: a slow sideways arc with yaw, camera looking along +z."""
    from scipy.spatial.transform import Rotation

    poses = np.tile(np.eye(4), (n, 1, 1))
    for i in range(n):
        poses[i, :3, :3] = Rotation.from_euler(
            "yxz", [i * step_deg, 0.3 * i * step_deg, 0], degrees=True
        ).as_matrix()
        poses[i, :3, 3] = [i * step_m, -0.2 * i * step_m, 0.3 * i * step_m]
    return poses
