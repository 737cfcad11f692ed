"""Ray-cast the built-in layouts with simulated Kinect cameras and keep the ground truth."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import numpy.typing as npt
from afford.errors import AffordError

from .._types import Mask, Points
from ..primitives import Cylinder, Plane, Sphere
from ..scene import Scene
from ._fuse import bare_cloud
from ._scenes import BUILDERS, PartSpec, SceneSpec
from ._sensor import KINECT, KinectNoise, camera_rays, intrinsics
from ._shapes import Ball, Piece, Rect, Tube

SCENES: tuple[str, ...] = tuple(BUILDERS)

GroundTruth = Plane | Cylinder | Sphere


class SyntheticSceneError(AffordError):
    """A bad argument to the synthetic scene generator (names the argument)."""


@dataclass(frozen=True, eq=False)
class SyntheticFrame:
    """One simulated RGB-D view (depth only).

    Attributes
    ----------
    depth_m : (H, W) float32
        Depth along the optical axis, metres; NaN where the sensor returned nothing.
    labels : (H, W) int32
        Ground-truth part per pixel; -1 for invalid pixels and for flying pixels.
    T_world_camera : (4, 4) float64
        Camera-to-world pose of the optical frame (x right, y down, z forward):
        ``p_world = T_world_camera @ [p_camera, 1]``.
    intrinsics : (3, 3) float64
        Pinhole matrix ``[[fx, 0, cx], [0, fy, cy], [0, 0, 1]]``, pixels.
    """

    depth_m: npt.NDArray[np.float32]
    labels: npt.NDArray[np.int32]
    T_world_camera: npt.NDArray[np.float64]
    intrinsics: npt.NDArray[np.float64]


@dataclass(frozen=True, eq=False)
class SyntheticScene:
    """A generated scene with its ground truth.

    Attributes
    ----------
    name : str
        Layout name, one of `SCENES`.
    scene : Scene
        World-frame cloud (z up, metres) of all views concatenated in view order, each view's
        pixels row-major: point ``v·H·W + r·W + c`` is pixel (r, c) of ``frames[v]``. Invalid
        points are NaN and ``valid`` is False there. ``fields["view"]`` is the view per point.
    labels : (N,) int32
        Ground-truth part index per point (index into `parts` and `primitives`); -1 for invalid
        points and for flying pixels (valid points that lie on no surface).
    parts : tuple of str
        Part names (``"floor"``, ``"chair_leg_0"``, ...).
    primitives : tuple of Plane, Cylinder or Sphere
        True parameters of each part, ``id`` = part index, ``n_points`` = generated valid points
        on it, ``rms = 0``, ``seed = 0``, ``height`` = height of the centroid (planes) or centre
        (cylinders, spheres) above the floor, ``camera_distance`` = its distance to the nearest
        camera. Plane ``area`` / ``extent`` describe the whole true face, seen or not.
    frames : tuple of SyntheticFrame
        The per-view depth images, labels, poses and intrinsics.
    intrinsics : (3, 3) float64
        Pinhole matrix shared by all views.
    seed : int
        Seed of the sensor noise.
    noise : KinectNoise
        Sensor model used.
    thin : tuple of str
        Parts too small for 200 points at 1 cm voxels (legs, handles, rails, posts).
    """

    name: str
    scene: Scene
    labels: npt.NDArray[np.int32]
    parts: tuple[str, ...]
    primitives: tuple[GroundTruth, ...]
    frames: tuple[SyntheticFrame, ...]
    intrinsics: npt.NDArray[np.float64]
    seed: int
    noise: KinectNoise
    thin: tuple[str, ...] = ()

    @property
    def n_views(self) -> int:
        """Number of simulated camera views."""
        return len(self.frames)

    def part_index(self, name: str) -> int:
        """Index of part ``name``; raises SyntheticSceneError naming the known parts."""
        try:
            return self.parts.index(name)
        except ValueError:
            raise SyntheticSceneError(
                f"scene {self.name!r}: no part {name!r}; parts are {', '.join(self.parts)}"
            ) from None

    def part_mask(self, name: str) -> Mask:
        """(N,) bool mask of the points on part ``name``."""
        return self.labels == self.part_index(name)


def _check_int(value: object, name: str, lo: int) -> int:
    if isinstance(value, bool) or not isinstance(value, (int, np.integer)) or value < lo:
        raise SyntheticSceneError(f"make_scene: {name} must be an integer >= {lo}, got {value!r}")
    return int(value)


def _window(
    piece: Piece, pose: npt.NDArray[np.float64], k: npt.NDArray[np.float64], width: int, height: int
) -> tuple[int, int, int, int] | None:
    """Pixel rows/cols ``(r0, r1, c0, c1)`` that can see ``piece``; None if it is out of view.

    The perspective image of a convex hull in front of the camera is the hull of its projected
    corners, so their bounding box (plus a pixel) is conservative. A piece reaching behind the
    image plane gets the whole image.
    """
    corners = piece.bounds()
    p_cam = (corners - pose[:3, 3]) @ pose[:3, :3]
    z = p_cam[:, 2]
    if (z <= 0.0).all():
        return None
    if (z <= 1e-3).any():
        return 0, height, 0, width
    u = k[0, 0] * p_cam[:, 0] / z + k[0, 2]
    v = k[1, 1] * p_cam[:, 1] / z + k[1, 2]
    c0, c1 = max(int(np.floor(u.min())) - 1, 0), min(int(np.ceil(u.max())) + 2, width)
    r0, r1 = max(int(np.floor(v.min())) - 1, 0), min(int(np.ceil(v.max())) + 2, height)
    if c0 >= c1 or r0 >= r1:
        return None
    return r0, r1, c0, c1


def _cast(
    spec: SceneSpec,
    pose: npt.NDArray[np.float64],
    k: npt.NDArray[np.float64],
    rays: npt.NDArray[np.float64],
):
    """Nearest hit per pixel for rays (3, H, W): depth (inf on a miss), part id (-1), |cos|."""
    _, height, width = rays.shape
    origin = pose[:3, 3]
    pieces = [(p, i) for i, part in enumerate(spec.parts) for p in part.pieces]
    t_best = np.full((height, width), np.inf)
    win = np.full((height, width), -1, dtype=np.intp)
    for j, (piece, _) in enumerate(pieces):
        box = _window(piece, pose, k, width, height)
        if box is None:
            continue
        r0, r1, c0, c1 = box
        sub = rays[:, r0:r1, c0:c1].reshape(3, -1)
        t = piece.intersect(origin, sub).reshape(r1 - r0, c1 - c0)
        closer = t < t_best[r0:r1, c0:c1]
        t_best[r0:r1, c0:c1][closer] = t[closer]
        win[r0:r1, c0:c1][closer] = j
    t_best, win = t_best.ravel(), win.ravel()
    flat = rays.reshape(3, -1)
    cos = np.ones(t_best.shape[0])
    label = np.full(t_best.shape[0], -1, dtype=np.int32)
    order = np.argsort(win, kind="stable")
    starts = np.searchsorted(win[order], np.arange(len(pieces) + 1))
    for j, (piece, part_id) in enumerate(pieces):
        idx = order[starts[j] : starts[j + 1]]
        if idx.size == 0:
            continue
        d = flat[:, idx].T
        n = piece.normals_at(origin + t_best[idx, None] * d)
        cos[idx] = np.abs(np.einsum("ij,ij->i", n, d)) / np.linalg.norm(d, axis=1)
        label[idx] = part_id
    return t_best, label, cos


def _flying_pixels(z: npt.NDArray[np.float64], noise: KinectNoise, rng: np.random.Generator):
    """Mask of flying pixels and their depths, interpolated towards the far-off neighbour."""
    h, w = z.shape
    zp = np.pad(z, 1, constant_values=np.nan)
    neighbours = np.stack(
        [zp[1 : h + 1, 2:], zp[1 : h + 1, :w], zp[2:, 1 : w + 1], zp[:h, 1 : w + 1]]
    )
    diff = neighbours - z
    diff[~np.isfinite(diff)] = 0.0
    k = np.argmax(np.abs(diff), axis=0)
    jump = np.take_along_axis(diff, k[None], axis=0)[0]
    u = rng.random((h, w))
    frac = rng.uniform(0.2, 0.8, (h, w))
    with np.errstate(invalid="ignore"):
        edge = np.isfinite(z) & (
            np.abs(jump) > np.maximum(noise.edge_jump_m, noise.edge_jump_rel * z)
        )
    fly = edge & (u < noise.flying_probability)
    return fly, np.where(fly, z + frac * jump, z)


def sense_depth(
    z_true: npt.NDArray[np.float64],
    cos: npt.NDArray[np.float64],
    noise: KinectNoise,
    rng: np.random.Generator,
):
    """Apply the Kinect model to one (H, W) true-depth image -> (depth with NaN, flying mask).

    ``z_true`` is the exact depth along the optical axis (inf or NaN on a miss), ``cos`` the
    |cosine| of the incidence angle per pixel; any ray caster can feed it (the generated scenes,
    ``afford.experiment``'s MuJoCo head camera).
    """
    z = np.where(np.isfinite(z_true), z_true, np.nan)
    fly, z = _flying_pixels(z, noise, rng)
    gauss = rng.standard_normal(z.shape)
    keep_draw = rng.random(z.shape)
    with np.errstate(invalid="ignore"):
        z = z + noise.axial_sigma_m(z) * gauss
        if noise.subpixel > 0:
            z = noise.quantise(z)
        ok = (
            np.isfinite(z)
            & (z >= noise.min_range_m)
            & (z <= noise.max_range_m)
            & (keep_draw < noise.keep_probability(cos))
        )
    return np.where(ok, z, np.nan), fly & ok


def _ground_truth(
    part: PartSpec, part_id: int, n_points: int, cams: Points, floor_z: float
) -> GroundTruth:
    common: dict[str, object] = {"id": part_id, "n_points": n_points, "rms": 0.0, "seed": 0}

    def vec(v: npt.ArrayLike) -> tuple[float, float, float]:  # plain floats, no -0.0
        x, y, z = (float(c) + 0.0 for c in np.asarray(v, dtype=np.float64))
        return (x, y, z)

    if part.kind == "plane":
        rects = [p for p in part.pieces if isinstance(p, Rect)]
        n, u, v = rects[0].normal, rects[0].u, rects[0].v
        areas = np.array([r.area_m2 for r in rects])
        centroid = (areas[:, None] * np.array([r.center for r in rects])).sum(0) / areas.sum()
        corners = np.concatenate([r.corners() for r in rects])
        ext_u, ext_v = float(np.ptp(corners @ u)), float(np.ptp(corners @ v))
        axes = (u, v) if ext_u >= ext_v else (v, u)
        prim: GroundTruth = Plane(
            normal=vec(n),
            offset=float(-n @ centroid),
            centroid=vec(centroid),
            area=float(areas.sum()),
            extent=(max(ext_u, ext_v), min(ext_u, ext_v)),
            axes=(vec(axes[0]), vec(axes[1])),
            **common,
        )
        centre = centroid
    elif part.kind == "cylinder":
        (tube,) = part.pieces
        assert isinstance(tube, Tube)
        axis = tube.axis.copy()
        nz = np.flatnonzero(np.abs(axis[::-1]) > 1e-12)  # z first, then y, then x positive
        if axis[::-1][nz[0]] < 0:
            axis = -axis
        centre = tube.start + 0.5 * tube.length_m * tube.axis
        prim = Cylinder(
            axis=vec(axis), center=vec(centre), radius=tube.radius_m, length=tube.length_m,
            **common,
        )  # fmt: skip
    else:
        (ball,) = part.pieces
        assert isinstance(ball, Ball)
        centre = ball.center
        prim = Sphere(center=vec(centre), radius=ball.radius_m, **common)
    return prim.model_copy(
        update={
            "height": float(centre[2] - floor_z),
            "camera_distance": float(np.linalg.norm(cams - centre, axis=1).min()),
        }
    )


def make_scene(
    name: str,
    *,
    n_views: int = 3,
    width: int = 640,
    height: int = 480,
    seed: int = 0,
    noise: KinectNoise = KINECT,
    bare: bool = False,
    fuse_voxel_m: float | None = None,
) -> SyntheticScene:
    """Generate a built-in scene seen by ``n_views`` simulated Kinect cameras.

    Parameters
    ----------
    name : str
        One of `SCENES`: ``"obstacle"``, ``"tunnel"``, ``"staircase"``, ``"kitchen"``.
    n_views : int, >= 1
        Number of camera views; poses are spread over a fixed arc around the scene (views
        depend on ``n_views`` only, never on ``seed``).
    width, height : int, >= 8
        Image size, pixels. The focal length scales with ``width`` (525 px at 640).
    seed : int, >= 0
        Seed of the sensor noise; the same arguments give bit-identical output.
    noise : KinectNoise
        Sensor model; `NOISELESS` gives exact depths (range limits kept).
    bare : bool
        Hand the scene over as a SLAM system would (`afford.geometry.synthetic._fuse`): one
        world-frame cloud of the valid points only, x y z, no ``view`` field and no sensor
        positions (``scene.camera_origins_known`` False); ``labels`` follow its points, the
        frames stay as the ground truth's record. 6 views give ~1.5 M points.
    fuse_voxel_m : float, optional
        With ``bare``: voxel-fuse the views like a SLAM map (mean point per voxel of this size,
        m, majority label); None keeps every valid point.

    Returns
    -------
    SyntheticScene
        Cloud, labels, ground-truth primitives and frames.

    Raises
    ------
    SyntheticSceneError
        For an unknown ``name`` or an out-of-range argument.
    """
    if name not in BUILDERS:
        raise SyntheticSceneError(
            f"make_scene: unknown scene {name!r}; choose one of {', '.join(SCENES)}"
        )
    n_views = _check_int(n_views, "n_views", 1)
    width = _check_int(width, "width", 8)
    height = _check_int(height, "height", 8)
    seed = _check_int(seed, "seed", 0)
    if not isinstance(noise, KinectNoise):
        raise SyntheticSceneError(
            f"make_scene: noise must be a KinectNoise, got {type(noise).__name__}"
        )
    spec = BUILDERS[name]()
    poses = spec.cameras(n_views)
    k = intrinsics(width, height)
    d_cam = np.ascontiguousarray(camera_rays(k, width, height).T)  # (3, H·W), z = 1
    frames: list[SyntheticFrame] = []
    points, labels = [], []
    for view, pose in enumerate(poses):
        rot, origin = pose[:3, :3], pose[:3, 3]
        rays = (rot @ d_cam).reshape(3, height, width)
        t, label, cos = _cast(spec, pose, k, rays)
        rng = np.random.default_rng([seed, view])
        depth, fly = sense_depth(t.reshape(height, width), cos.reshape(height, width), noise, rng)
        z = depth.ravel()
        label = np.where(np.isfinite(z) & ~fly.ravel(), label, -1).astype(np.int32)
        points.append((rot @ (d_cam * z)).T + origin)
        labels.append(label)
        frames.append(
            SyntheticFrame(depth.astype(np.float32), label.reshape(height, width), pose, k.copy())
        )
    pts = np.concatenate(points)
    lab = np.concatenate(labels)
    valid = np.isfinite(pts).all(axis=1)
    cams = np.array([p[:3, 3] for p in poses])
    counts = np.bincount(lab[lab >= 0], minlength=len(spec.parts))
    prims = tuple(
        _ground_truth(part, i, int(counts[i]), cams, spec.floor_z_m)
        for i, part in enumerate(spec.parts)
    )
    scene = Scene(
        points=pts,
        valid=valid,
        up=np.array([0.0, 0.0, 1.0]),
        up_source="given",
        fields={"view": np.repeat(np.arange(n_views, dtype=np.int32), width * height)},
        camera_origins=cams,
        source={
            "path": f"synthetic:{name}",
            "format": "synthetic",
            "frame": "world_z_up",
            "name": name,
            "n_views": n_views,
            "width": width,
            "height": height,
            "seed": seed,
            "n_points": int(pts.shape[0]),
            "description": spec.description,
        },
    )
    if bare:
        scene, lab = bare_cloud(scene, lab, fuse_voxel_m=fuse_voxel_m)
        counts = np.bincount(lab[lab >= 0], minlength=len(spec.parts))
        prims = tuple(
            p.model_copy(update={"n_points": int(c)}) for p, c in zip(prims, counts, strict=True)
        )
    elif fuse_voxel_m is not None:
        raise SyntheticSceneError("make_scene: fuse_voxel_m needs bare=True")
    return SyntheticScene(
        name=name,
        scene=scene,
        labels=lab,
        parts=tuple(p.name for p in spec.parts),
        primitives=prims,
        frames=tuple(frames),
        intrinsics=k,
        seed=seed,
        noise=noise,
        thin=tuple(p.name for p in spec.parts if p.thin),
    )
