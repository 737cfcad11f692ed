"""RGB-D frames: depth images, intrinsics, camera poses, back-projection and fusion.

Conventions
-----------
* Back-projected points are in the depth camera's optical frame (``camera_optical``: x right,
  y down, z forward, metres): ``p = ((u - cx) z / fx, (v - cy) z / fy, z)`` for pixel column ``u``
  and row ``v``; no lens undistortion is applied.
* Poses are camera-to-world 4 x 4 matrices, ``p_world = T_world_camera @ p_camera``.
* Fused clouds keep every pixel of every frame (frame order, then row-major pixel order), invalid
  pixels as NaN rows, unless the caller asks for a voxel filter.

The registration stage (``afford.geometry.register``) estimates poses for frames that have none
and calls `fuse_frames` with them.
"""

from __future__ import annotations

import re
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ..scene import Scene
from ..voxel import voxel_downsample
from ._cloud import finite_rows
from ._errors import SceneReadError
from .camera import Intrinsics, intrinsics_for_image, read_intrinsics, read_pose
from .images import read_color, read_depth, read_depth_raw

__all__ = [
    "DEFAULT_DEPTH_SCALE_M",
    "Intrinsics",
    "RGBDFrames",
    "backproject",
    "find_frames",
    "fuse_frames",
    "read_color",
    "read_depth",
    "read_intrinsics",
    "read_pose",
    "voxel_filter",
]

DEFAULT_DEPTH_SCALE_M = 0.001
"""Metres per depth unit assumed when nothing says otherwise (uint16 millimetres, Kinect-class)."""

_DEPTH_EXT = (".png", ".tif", ".tiff")
_COLOR_EXT = (".jpg", ".jpeg", ".png", ".tif", ".tiff")
_DEPTH_TOKEN = re.compile(r"depth", re.IGNORECASE)
_COLOR_TOKEN = re.compile(r"colou?r|rgb", re.IGNORECASE)
_POSE_TOKEN = re.compile(r"pose", re.IGNORECASE)


@dataclass(frozen=True, eq=False)
class RGBDFrames:
    """A sequence of depth frames that share one camera.

    Attributes
    ----------
    depth_paths : tuple of Path
        Depth images in frame order.
    color_paths : tuple of (Path or None), or None
        Colour image per frame (None entries where a frame has none), or None for no colour.
    poses : (F, 4, 4) float64 or None
        Camera-to-world pose per frame, or None when the frames are not registered.
    intrinsics : Intrinsics
        Depth camera model.
    depth_scale_m : float
        Metres per depth unit (0.001 for uint16 millimetres).
    invalid_values : tuple of int
        Raw depth values that mean "no measurement".
    source : dict
        Where all this came from (folder, intrinsics file, notes).
    """

    depth_paths: tuple[Path, ...]
    color_paths: tuple[Path | None, ...] | None
    poses: npt.NDArray[np.float64] | None
    intrinsics: Intrinsics
    depth_scale_m: float
    invalid_values: tuple[int, ...] = (0,)
    source: dict[str, object] = field(default_factory=dict)

    def __len__(self) -> int:
        return len(self.depth_paths)

    def head(self, n: int | None) -> RGBDFrames:
        """The first ``n`` frames (all when ``n`` is None)."""
        if n is None or n >= len(self):
            return self
        if n < 1:
            raise ValueError(f"max_frames must be >= 1, got {n}")
        return replace(
            self,
            depth_paths=self.depth_paths[:n],
            color_paths=None if self.color_paths is None else self.color_paths[:n],
            poses=None if self.poses is None else self.poses[:n],
        )


# --------------------------------------------------------------------------------------- images
def _rays(intrinsics: Intrinsics) -> npt.NDArray[np.float64]:
    """(H*W, 3) rays ``((u - cx)/fx, (v - cy)/fy, 1)`` in row-major pixel order."""
    u = (np.arange(intrinsics.width, dtype=np.float64) - intrinsics.cx) / intrinsics.fx
    v = (np.arange(intrinsics.height, dtype=np.float64) - intrinsics.cy) / intrinsics.fy
    rays = np.ones((intrinsics.height, intrinsics.width, 3))
    rays[:, :, 0] = u[None, :]
    rays[:, :, 1] = v[:, None]
    return rays.reshape(-1, 3)


def backproject(depth_m: npt.ArrayLike, intrinsics: Intrinsics) -> npt.NDArray[np.float64]:
    """Back-project a depth image into camera-optical points.

    Parameters
    ----------
    depth_m : (H, W) array
        Depth (distance along the optical axis), metres; NaN where invalid.
    intrinsics : Intrinsics
        Must match the image size.

    Returns
    -------
    (H*W, 3) float64
        ``camera_optical`` points in row-major pixel order; NaN rows where the depth is invalid.
    """
    depth = np.asarray(depth_m, dtype=np.float64)
    if depth.shape != (intrinsics.height, intrinsics.width):
        raise ValueError(
            f"depth image is {depth.shape[1] if depth.ndim == 2 else '?'} x "
            f"{depth.shape[0]} px, the intrinsics are {intrinsics.width} x {intrinsics.height}"
        )
    pts = _rays(intrinsics) * depth.reshape(-1, 1)
    pts[~np.isfinite(depth.reshape(-1))] = np.nan
    return pts


# ------------------------------------------------------------------------------------ discovery
def _natural_key(path: Path) -> list:
    return [int(t) if t.isdigit() else t for t in re.split(r"(\d+)", path.name)]


def _frame_key(path: Path, token: re.Pattern[str]) -> str:
    name = path.name
    for ext in (".txt", *_COLOR_EXT):
        if name.lower().endswith(ext):
            name = name[: -len(ext)]
            break
    return token.sub("", name, count=1).strip("._-").lower()


def find_frames(folder: str | Path) -> RGBDFrames:
    """Find RGB-D frames in a folder without a manifest.

    Recognised: depth images whose name contains ``depth`` (``frame-000000.depth.png``,
    ``*_depth.tiff``, ``depth_0.png``, or any image in a ``depth/`` sub-folder), colour images
    with the same name but ``color``/``colour``/``rgb`` (``.jpg``/``.png``/``.tiff``), poses
    ``*pose*.txt`` with the same frame name, and one camera model: ``camera-intrinsics.txt``,
    ``intrinsics.json``/``.yaml``/``.yml``/``.txt``, or a calibration ``*.xml``
    (see `read_intrinsics`). The depth scale comes from the camera model file, else
    `DEFAULT_DEPTH_SCALE_M` (noted in ``source["notes"]``).

    Raises
    ------
    SceneReadError
        No depth images, no camera model, or poses for only some frames.
    """
    folder = Path(folder)
    if not folder.is_dir():
        raise SceneReadError(folder, "not a folder")
    files = sorted((p for p in folder.iterdir() if p.is_file()), key=_natural_key)
    depth = [p for p in files if p.suffix.lower() in _DEPTH_EXT and _DEPTH_TOKEN.search(p.name)]
    for sub in ("depth",):
        if not depth and (folder / sub).is_dir():
            depth = sorted(
                (p for p in (folder / sub).iterdir() if p.suffix.lower() in _DEPTH_EXT),
                key=_natural_key,
            )
    if not depth:
        raise SceneReadError(folder, "no depth images (*depth*.png / .tiff) in this folder")
    notes: list[str] = []

    color_by_key = {
        _frame_key(p, _COLOR_TOKEN): p
        for p in files
        if p.suffix.lower() in _COLOR_EXT and _COLOR_TOKEN.search(p.name)
        and not _DEPTH_TOKEN.search(p.name)
    }  # fmt: skip
    pose_by_key = {
        _frame_key(p, _POSE_TOKEN): p
        for p in files
        if p.suffix.lower() == ".txt" and _POSE_TOKEN.search(p.name)
    }
    keys = [_frame_key(p, _DEPTH_TOKEN) for p in depth]
    colors = tuple(color_by_key.get(k) for k in keys)
    color_paths = colors if any(c is not None for c in colors) else None
    pose_files = [pose_by_key.get(k) for k in keys]
    poses = None
    if any(p is not None for p in pose_files):
        missing = [d for d, p in zip(depth, pose_files, strict=True) if p is None]
        if missing:
            raise SceneReadError(
                missing[0],
                f"no pose file for this depth frame ({len(missing)} of {len(depth)} "
                "frames lack one); give every frame a pose or none",
            )
        poses = np.stack([read_pose(p) for p in pose_files])

    first = read_depth_raw(depth[0])
    height, width = first.shape
    candidates = [
        folder / n
        for n in ("camera-intrinsics.txt", "intrinsics.json", "intrinsics.yaml", "intrinsics.yml",
                  "intrinsics.txt", "calib_params.xml")
    ]  # fmt: skip
    candidates += [p for p in files if p.suffix.lower() == ".xml"]
    intr_path = next((p for p in candidates if p.is_file()), None)
    if intr_path is None:
        raise SceneReadError(
            folder,
            "RGB-D frames need intrinsics: add camera-intrinsics.txt (3 x 3) or "
            "intrinsics.json/yaml with fx, fy, cx, cy, depth_scale",
        )
    intrinsics, scale = intrinsics_for_image(intr_path, width=width, height=height)
    if scale is None:
        scale = DEFAULT_DEPTH_SCALE_M
        notes.append(f"depth scale not given: assumed {scale} m per unit (uint16 millimetres)")
    invalid = (0, 65535) if first.dtype == np.uint16 else (0,)
    return RGBDFrames(
        depth_paths=tuple(depth),
        color_paths=color_paths,
        poses=poses,
        intrinsics=intrinsics,
        depth_scale_m=float(scale),
        invalid_values=invalid,
        source={"path": str(folder), "intrinsics_file": str(intr_path), "notes": notes},
    )


# --------------------------------------------------------------------------------------- fusion
def voxel_filter(
    points: npt.NDArray[np.float64],
    colors: npt.NDArray[np.uint8] | None,
    *,
    voxel_m: float,
) -> tuple[npt.NDArray[np.float64], npt.NDArray[np.uint8] | None]:
    """Replace the finite points of each ``voxel_m`` cube by their mean (colour: mean colour).

    Returns the filtered points (voxel order) and colours; non-finite rows are dropped.
    """
    if not voxel_m > 0:
        raise ValueError(f"voxel_m must be > 0, got {voxel_m}")
    ok = finite_rows(points)
    pts = points[ok]
    if pts.shape[0] == 0:
        return pts.reshape(0, 3), None if colors is None else colors[:0]
    out, inverse, counts = voxel_downsample(pts, voxel_m)
    out_c = None
    if colors is not None:
        c = colors[ok].astype(np.float64)
        n = len(counts)
        out_c = np.zeros((n, 3), dtype=np.uint8)
        for j in range(3):
            out_c[:, j] = np.rint(np.bincount(inverse, weights=c[:, j], minlength=n) / counts)
    return out, out_c


def fuse_frames(
    frames: RGBDFrames,
    poses: npt.NDArray[np.float64] | None = None,
    *,
    voxel_m: float | None = None,
    up: npt.ArrayLike | str | None = None,
    manifest_up: npt.ArrayLike | None = None,
    frame_name: str | None = None,
) -> Scene:
    """Back-project every frame and express it in the world frame of the poses.

    Parameters
    ----------
    frames : RGBDFrames
        The frames (see `find_frames`).
    poses : (F, 4, 4) array, optional
        Camera-to-world poses overriding ``frames.poses`` (the registration stage passes its own).
        A single frame without any pose is used as is (world = its camera frame).
    voxel_m : float, optional
        If given, the fused cloud is voxel-filtered at this size (then points no longer line up
        with pixels). By default every pixel of every frame is kept.
    up, manifest_up
        Passed to `afford.geometry.up.resolve_up` (with the camera poses).
    frame_name : str, optional
        Name of the world frame for ``source`` (``"camera_optical"`` for one unposed frame).

    Returns
    -------
    Scene
        ``points`` (F*H*W, 3) in frame then pixel order (NaN rows for invalid pixels),
        ``camera_origins`` the pose translations, ``colors`` when every frame has a colour image
        of the depth image's size.

    Raises
    ------
    SceneReadError
        Several frames without poses (register them first: ``afford register``), a pose count
        that differs from the frame count, a frame whose size differs from the first.
    """
    from ..up import resolve_up_info  # local: up.py imports open3d lazily too

    n = len(frames)
    if n == 0:
        raise SceneReadError(frames.source.get("path", "<frames>"), "no depth frames")
    folder = frames.source.get("path", str(frames.depth_paths[0].parent))
    notes = list(frames.source.get("notes", []))
    if poses is None:
        poses = frames.poses
    identity_pose = False
    if poses is None:
        if n > 1:
            raise SceneReadError(
                folder,
                f"{n} depth frames have no camera poses: register them first with "
                "`afford register` (or pass max_frames=1 to use one frame)",
            )
        poses = np.eye(4)[None]
        identity_pose = True
        frame_name = frame_name or "camera_optical"
        notes.append("single frame without a pose: world frame = its camera optical frame")
    poses = np.asarray(poses, dtype=np.float64)
    if poses.shape != (n, 4, 4):
        raise SceneReadError(folder, f"expected {n} poses of 4 x 4, got shape {poses.shape}")
    if not np.isfinite(poses).all():
        bad = int(np.flatnonzero(~np.isfinite(poses).all(axis=(1, 2)))[0])
        raise SceneReadError(frames.depth_paths[bad], "pose of this frame is not finite")

    intr = frames.intrinsics
    rays = _rays(intr)
    ray_x, ray_y = np.ascontiguousarray(rays[:, 0]), np.ascontiguousarray(rays[:, 1])
    hw = intr.width * intr.height
    col = np.empty(hw)
    points = np.empty((n * hw, 3))  # every row is written in the loop below
    colors = np.zeros((n * hw, 3), dtype=np.uint8) if frames.color_paths is not None else None
    for i, dpath in enumerate(frames.depth_paths):
        depth = read_depth(
            dpath, depth_scale_m=frames.depth_scale_m, invalid_values=frames.invalid_values
        )
        if depth.shape != (intr.height, intr.width):
            raise SceneReadError(
                dpath,
                f"depth image is {depth.shape[1]} x {depth.shape[0]} px, expected "
                f"{intr.width} x {intr.height} (the intrinsics / first frame)",
            )
        z = depth.reshape(-1).astype(np.float64)
        R, t = poses[i, :3, :3], poses[i, :3, 3]
        # p_world = R @ (ray * z) + t, written coordinate by coordinate on contiguous columns
        # (BLAS matmul is an order of magnitude slower on arrays holding NaN rows; (N, 1) x (3,)
        # broadcasts run 40 % slower than these 1-D passes, in the same operations and order)
        out = points[i * hw : (i + 1) * hw]
        for j in range(3):
            np.multiply(ray_x, R[j, 0], out=col)
            col += ray_y * R[j, 1]
            col += R[j, 2]  # the rays' z component is 1
            col *= z
            col += t[j]
            out[:, j] = col
        if colors is not None:
            cpath = frames.color_paths[i]
            rgb = read_color(cpath) if cpath is not None else None
            if rgb is None or rgb.shape[:2] != depth.shape:
                why = "missing" if rgb is None else f"{rgb.shape[1]} x {rgb.shape[0]} px"
                notes.append(f"colour dropped: frame {i} colour image {why}")
                colors = None
            else:
                colors[i * hw : (i + 1) * hw] = rgb.reshape(-1, 3)
    valid = finite_rows(points)
    source: dict[str, object] = {
        "path": str(folder),
        "format": "rgbd",
        "frames": n,
        "depth_files": [str(p) for p in frames.depth_paths],
        "intrinsics": {k: getattr(intr, k) for k in ("fx", "fy", "cx", "cy", "width", "height")},
        "depth_scale_m": frames.depth_scale_m,
        "invalid_values": list(frames.invalid_values),
        "frame": frame_name or "world (frame of the camera poses)",
    }
    for key in ("intrinsics_file", "manifest"):
        if key in frames.source:
            source[key] = frames.source[key]
    if voxel_m is not None:
        n_before = int(valid.sum())
        points, colors = voxel_filter(points, colors, voxel_m=voxel_m)
        valid = np.ones(points.shape[0], dtype=bool)
        notes.append(
            f"voxel-filtered at {voxel_m} m: {n_before} valid pixels -> {points.shape[0]} points "
            "(points no longer line up with pixels)"
        )
    source["n_points"] = int(points.shape[0])
    source["notes"] = notes
    up_vec, up_source, info = resolve_up_info(
        points, valid, up=up, frame=frame_name, manifest_up=manifest_up,
        camera_poses=None if identity_pose else poses,
    )  # fmt: skip
    source["up"] = info
    fields = {}
    if voxel_m is None:  # points still in frame then pixel order: each one's frame is known
        fields["view"] = np.repeat(np.arange(n, dtype=np.int32), hw)
    return Scene(
        points=points,
        valid=valid,
        up=up_vec,
        up_source=up_source,
        colors=colors,
        fields=fields,
        camera_origins=poses[:, :3, 3].copy(),
        source=source,
    )
