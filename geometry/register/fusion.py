"""Fuse registered depth frames into one cloud: streaming voxel filter or a TSDF.

Both functions stream: they hold one frame plus the running result, never the F·H·W points of
``afford.geometry.io.rgbd.fuse_frames`` (which keeps every pixel so that labels line up with
pixels; 77 frames at 640x480 are ~570 MB there). Frames whose pose is not finite (skipped by the
odometry) are left out and counted in ``source["skipped_frames"]``.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable

import numpy as np
import numpy.typing as npt
import open3d as o3d

from ..scene import Scene
from ._cloud import CameraModel, RegisterInputError, check_depth, depth_points, to_o3d

__all__ = ["fuse_tsdf", "fuse_voxels", "write_ply"]


def _finish(
    pts: npt.NDArray[np.float64],
    colors: npt.NDArray[np.uint8] | None,
    poses: npt.NDArray[np.float64],
    used: list[int],
    source: dict[str, object],
) -> Scene:
    from ..up import resolve_up_info

    valid = np.ones(pts.shape[0], dtype=bool)
    cam = poses[used]
    up, up_source, info = resolve_up_info(pts, valid, camera_poses=cam)
    source = {**source, "n_points": int(pts.shape[0]), "up": info, "frames_used": used}
    return Scene(
        points=pts,
        valid=valid,
        up=up,
        up_source=up_source,
        colors=colors,
        camera_origins=cam[:, :3, 3].copy() if len(used) else np.zeros((1, 3)),
        source=source,
    )


def _check_poses(poses: npt.ArrayLike) -> npt.NDArray[np.float64]:
    P = np.asarray(poses, dtype=np.float64)
    if P.ndim != 3 or P.shape[1:] != (4, 4):
        raise RegisterInputError(f"poses: expected (F, 4, 4), got shape {P.shape}")
    return P


def fuse_voxels(
    depths: Iterable[npt.ArrayLike],
    poses: npt.ArrayLike,
    camera: CameraModel,
    *,
    voxel_m: float = 0.01,
    depth_min_m: float = 0.3,
    depth_max_m: float = 4.0,
    colors: Iterable[npt.ArrayLike | None] | None = None,
    progress: Callable[[int, int], None] | None = None,
) -> Scene:
    """Transform every frame to the world and keep one point (the mean) per ``voxel_m`` cube.

    Parameters
    ----------
    depths : iterable of (H, W) float32, metres, NaN invalid
    poses : (F, 4, 4) camera-to-world; non-finite poses are skipped
    camera : Intrinsics-like
    voxel_m : float, > 0
    depth_min_m, depth_max_m : float
        Depth range kept (Kinect-class depth beyond 4 m is mostly quantisation noise).
    colors : iterable of (H, W, 3) uint8 or None, optional
        Pixel-registered colour per frame. (7-Scenes colour is *not* registered to depth: the
        colours would be shifted; leave it out there.)
    """
    if not voxel_m > 0:
        raise RegisterInputError(f"voxel_m must be > 0, got {voxel_m}")
    P = _check_poses(poses)
    acc = o3d.geometry.PointCloud()
    used: list[int] = []
    col_iter = iter(colors) if colors is not None else None
    have_color = col_iter is not None
    for i, d in enumerate(depths):
        c = next(col_iter, None) if col_iter is not None else None
        if i >= len(P):
            raise RegisterInputError(f"more depth frames than poses ({len(P)})")
        if not np.isfinite(P[i]).all():
            continue
        depth = check_depth(d, camera, name=f"frame {i}")
        keep = (depth > depth_min_m) & (depth < depth_max_m)
        pts = depth_points(depth, camera, depth_min_m=depth_min_m, depth_max_m=depth_max_m)
        pc = to_o3d(pts @ P[i, :3, :3].T + P[i, :3, 3])
        if have_color:
            if c is None or np.asarray(c).shape[:2] != depth.shape:
                have_color = False
                acc.colors = o3d.utility.Vector3dVector(np.zeros((0, 3)))
            else:
                rgb = np.asarray(c)[..., :3][keep].astype(np.float64) / 255.0
                pc.colors = o3d.utility.Vector3dVector(rgb)
        acc += pc.voxel_down_sample(voxel_m)
        if not have_color and acc.has_colors():
            acc.colors = o3d.utility.Vector3dVector(np.zeros((0, 3)))
        if len(used) % 8 == 7:
            acc = acc.voxel_down_sample(voxel_m)
        used.append(i)
        if progress:
            progress(i + 1, len(P))
    acc = acc.voxel_down_sample(voxel_m)
    pts = np.asarray(acc.points).copy()
    cols = (
        np.clip(np.rint(np.asarray(acc.colors) * 255), 0, 255).astype(np.uint8)
        if have_color and acc.has_colors()
        else None
    )
    return _finish(
        pts,
        cols,
        P,
        used,
        {
            "format": "rgbd-fused",
            "method": f"voxel filter {voxel_m} m (mean per voxel)",
            "skipped_frames": int(len(P) - len(used)),
        },
    )


def fuse_tsdf(
    depths: Iterable[npt.ArrayLike],
    poses: npt.ArrayLike,
    camera: CameraModel,
    *,
    voxel_m: float = 0.01,
    sdf_trunc_m: float | None = None,
    depth_max_m: float = 4.0,
    weight_threshold: float = 1.0,
    progress: Callable[[int, int], None] | None = None,
) -> Scene:
    """Integrate the frames in a TSDF volume and extract its zero-crossing point cloud.

    Parameters
    ----------
    voxel_m : float
        TSDF voxel size, metres.
    sdf_trunc_m : float, optional
        Truncation distance; default ``4 * voxel_m``.
    depth_max_m : float
        Depth beyond this is ignored.
    weight_threshold : float
        Voxels observed fewer times than this are not extracted (1: every observed surface).

    Notes
    -----
    Uses open3d's tensor ``VoxelBlockGrid`` (hashed 8³-voxel blocks, the successor of
    ``ScalableTSDFVolume``): in open3d-cpu 0.20 here the legacy ``ScalableTSDFVolume`` and
    ``UniformTSDFVolume`` extracted no points at all, even from a single 7-Scenes frame with the
    open3d tutorial's own reading path. Depth is handed over as uint16 millimetres with invalid
    pixels 0 (open3d ignores ``depth_scale`` on float images, open3d #5147). No colour: 7-Scenes
    colour is not registered to depth.
    """
    import open3d.core as o3c

    if not voxel_m > 0:
        raise RegisterInputError(f"voxel_m must be > 0, got {voxel_m}")
    trunc = float(sdf_trunc_m or 4.0 * voxel_m)
    P = _check_poses(poses)
    dev = o3c.Device("CPU:0")
    vbg = o3d.t.geometry.VoxelBlockGrid(
        attr_names=("tsdf", "weight"),
        attr_dtypes=(o3c.float32, o3c.float32),
        attr_channels=((1), (1)),
        voxel_size=float(voxel_m),
        block_resolution=8,
        block_count=10_000,  # initial capacity; the hash map grows
        device=dev,
    )
    K = o3c.Tensor(np.asarray(camera_matrix(camera)), o3c.Dtype.Float64)
    used: list[int] = []
    for i, d in enumerate(depths):
        if i >= len(P):
            raise RegisterInputError(f"more depth frames than poses ({len(P)})")
        if not np.isfinite(P[i]).all():
            continue
        depth = check_depth(d, camera, name=f"frame {i}")
        mm = np.rint(np.nan_to_num(depth, nan=0.0) * 1000.0).clip(0, 65535).astype(np.uint16)
        img = o3d.t.geometry.Image(o3c.Tensor(mm))
        ext = o3c.Tensor(np.linalg.inv(P[i]), o3c.Dtype.Float64)  # world-to-camera
        blocks = vbg.compute_unique_block_coordinates(img, K, ext, 1000.0, float(depth_max_m))
        vbg.integrate(blocks, img, K, ext, 1000.0, float(depth_max_m), trunc / float(voxel_m))
        used.append(i)
        if progress:
            progress(i + 1, len(P))
    # open3d 0.20 sizes its output buffer from a guess and, when the guess is short, fails in
    # SetPointColors (shape {0}); give it an upper bound: every allocated voxel
    _estimate = int(vbg.hashmap().size()) * 8**3
    pts = (
        vbg.extract_point_cloud(weight_threshold, _estimate)
        .point.positions.numpy()
        .astype(np.float64)
        if used
        else np.zeros((0, 3))
    )
    return _finish(
        np.ascontiguousarray(pts),
        None,
        P,
        used,
        {
            "format": "rgbd-tsdf",
            "method": f"TSDF (open3d VoxelBlockGrid) voxel {voxel_m} m, truncation {trunc} m",
            "skipped_frames": int(len(P) - len(used)),
        },
    )


def camera_matrix(camera: CameraModel) -> npt.NDArray[np.float64]:
    """3x3 K of an Intrinsics-like object."""
    return np.array([[camera.fx, 0.0, camera.cx], [0.0, camera.fy, camera.cy], [0.0, 0.0, 1.0]])


def write_ply(path, points: npt.ArrayLike, colors: npt.ArrayLike | None = None) -> int:
    """Write a binary little-endian PLY (float32 x y z [+ uint8 red green blue]); returns N.

    Non-finite points are dropped.
    """
    pts = np.asarray(points, dtype=np.float64).reshape(-1, 3)
    ok = np.isfinite(pts).all(axis=1)
    pts = pts[ok]
    fields = [("x", "<f4"), ("y", "<f4"), ("z", "<f4")]
    header_props = ["property float x", "property float y", "property float z"]
    if colors is not None:
        cols = np.asarray(colors, dtype=np.uint8).reshape(-1, 3)[ok]
        fields += [("red", "u1"), ("green", "u1"), ("blue", "u1")]
        header_props += ["property uchar red", "property uchar green", "property uchar blue"]
    rec = np.zeros(pts.shape[0], dtype=fields)
    rec["x"], rec["y"], rec["z"] = pts[:, 0], pts[:, 1], pts[:, 2]
    if colors is not None:
        rec["red"], rec["green"], rec["blue"] = cols[:, 0], cols[:, 1], cols[:, 2]
    header = "\n".join(
        ["ply", "format binary_little_endian 1.0", "comment written by afford register",
         f"element vertex {pts.shape[0]}", *header_props, "end_header"]
    ) + "\n"  # fmt: skip
    with open(path, "wb") as fh:
        fh.write(header.encode("ascii"))
        fh.write(rec.tobytes())
    return int(pts.shape[0])
