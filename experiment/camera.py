"""The robot's head camera in MuJoCo: depth by ray casting, Kinect noise, a fused `Scene`.

Each view casts one ray per pixel with ``mujoco.mj_multiRay`` from the camera's optical centre
(optical frame x right, y down, z forward; rays with z = 1, so MuJoCo's distance, in units of
the ray's length, is the depth along the optical axis). The robot's own geoms (group
``HAND_GROUP``) are skipped. The exact depths and incidence angles then go through afford's
Kinect v1 model (:func:`afford.geometry.synthetic.sense_depth`: axial noise, disparity
quantisation, 0.4-4 m range, grazing dropout, flying pixels), and the views are fused into one
world-frame :class:`afford.geometry.scene.Scene` with the camera positions, which
:func:`afford.extract.run_extract` takes as it takes any fused RGB-D scene.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from afford.geometry.scene import Scene
from afford.geometry.synthetic import KINECT, KinectNoise, look_at, sense_depth
from afford.geometry.synthetic._sensor import camera_rays, intrinsics

from .world import HAND_GROUP, World

__all__ = ["HeadCamera", "head_poses", "perceive"]
DIST0 = 1.5


@dataclass(frozen=True)
class HeadCamera:
    """Head camera settings: image size and number of views.

    The views are taken from standpoints on an arc in front of and to the left of the
    obstacles (the robot stepping sideways while it looks), at head height.
    """

    width_px: int = 320
    height_px: int = 240
    n_views: int = 3
    head_height_m: float = 1.5
    noise: KinectNoise = KINECT


def head_poses(
    cam: HeadCamera, target_m: tuple[float, float, float] = (0.0, 1.1, 0.3)
) -> list[np.ndarray]:
    """4x4 ``T_world_camera`` of each view (optical frame), looking at ``target_m``."""
    tgt = np.asarray(target_m, dtype=float)
    poses = []
    n = cam.n_views
    for i in range(n):
        f = 0.5 if n == 1 else i / (n - 1)
        az = np.radians(-165.0 + 55.0 * f)
        dist = DIST0 + 0.3 * ((0.5 + i * 0.381966) % 1.0)
        h = cam.head_height_m + 0.1 * (((0.25 + i * 0.618034) % 1.0) - 0.5)
        eye = np.array([tgt[0] + dist * np.cos(az), tgt[1] + dist * np.sin(az), h])
        poses.append(look_at(eye, tgt))
    return poses


def perceive(world: World, cam: HeadCamera, *, seed: int = 0, shot: int = 0) -> Scene:
    """Cast every view in the world's current state and fuse them into one `Scene`.

    ``seed`` and ``shot`` (the how-many-th perception of this run) seed the sensor noise, so
    runs are reproducible and successive perceptions see fresh noise.
    """
    import mujoco

    m, d = world.model, world.data
    mujoco.mj_forward(m, d)
    w, h = cam.width_px, cam.height_px
    k = intrinsics(w, h)
    d_cam = np.ascontiguousarray(camera_rays(k, w, h))  # (H·W, 3), z = 1
    groups = np.ones(6, dtype=np.uint8)
    groups[HAND_GROUP] = 0
    n = w * h
    geomid = np.zeros(n, dtype=np.int32)
    dist = np.zeros(n, dtype=np.float64)
    normal = np.zeros(3 * n, dtype=np.float64)
    poses = head_poses(cam)
    points, cams = [], []
    for view, pose in enumerate(poses):
        rot, origin = pose[:3, :3], pose[:3, 3]
        dirs = np.ascontiguousarray(d_cam @ rot.T)
        mujoco.mj_multiRay(
            m, d, origin.astype(float), dirs.ravel(), groups, 1, -1, geomid, dist, normal, n,
            cam.noise.max_range_m * 2.0,
        )  # fmt: skip
        hit = dist >= 0
        z_true = np.where(hit, dist, np.inf)
        nrm = normal.reshape(n, 3)
        cos = np.abs(np.einsum("ij,ij->i", nrm, dirs)) / np.linalg.norm(dirs, axis=1)
        cos = np.where(hit, cos, 1.0)
        rng = np.random.default_rng([seed, shot, view])
        depth, _ = sense_depth(z_true.reshape(h, w), cos.reshape(h, w), cam.noise, rng)
        z = depth.ravel()
        points.append((d_cam * z[:, None]) @ rot.T + origin)
        cams.append(origin)
    pts = np.concatenate(points)
    valid = np.isfinite(pts).all(axis=1)
    return Scene(
        points=pts,
        valid=valid,
        up=np.array([0.0, 0.0, 1.0]),
        up_source="given",
        fields={"view": np.repeat(np.arange(len(poses), dtype=np.int32), n)},
        camera_origins=np.array(cams),
        source={
            "path": f"mujoco:{world.scenario.name}#{shot}",
            "format": "mujoco",
            "frame": "world_z_up",
            "n_views": len(poses),
            "width": w,
            "height": h,
            "seed": seed,
            "n_points": int(pts.shape[0]),
        },
    )
