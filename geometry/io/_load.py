"""`load_scene`: one entry point for cloud files, manifest folders and RGB-D frame folders."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ..scene import Scene
from ..up import resolve_up_info
from ._cloud import MAX_COORD_M, CloudData, finite_rows
from ._errors import SceneReadError, UnitsError
from .manifest import (
    frames_from_manifest,
    load_manifest,
    manifest_camera_origins,
    manifest_entry,
    up_from_manifest,
)
from .pcd import read_pcd
from .ply import read_ply
from .rgbd import RGBDFrames, find_frames, fuse_frames
from .text import parse_columns, read_bin, read_npy, read_xyz

__all__ = ["MAX_COORD_M", "MIN_VALID_POINTS", "SUPPORTED_INPUTS", "load_scene", "read_cloud"]

MIN_VALID_POINTS = 3
"""Fewer valid points than this is not a scene."""

SUPPORTED_INPUTS = (
    "cloud files .ply (ascii/binary), .pcd (ascii/binary/binary_compressed), .xyz/.txt (N x 3 or "
    "N x 6), .npy (N x 3 or N x 6), .bin (raw float32, with --columns); a folder with a "
    "scene.yaml manifest; a folder of RGB-D frames "
    "(*depth*.png/.tiff + camera-intrinsics.txt or intrinsics.json/yaml, optional *.pose.txt)"
)

_READERS = {
    ".pcd": read_pcd,
    ".ply": read_ply,
    ".xyz": read_xyz,
    ".txt": read_xyz,
    ".csv": read_xyz,
    ".npy": read_npy,
    ".bin": read_bin,
}

# Millimetre detection (robust: far outliers such as the sewer pipes' z = -65.535 m don't count).
_MM_SPREAD = 50.0  # median distance of valid points from their median, in file units
_MM_ABS = 100.0  # median distance from the origin, in file units


def read_cloud(path: str | Path, *, columns=None) -> CloudData:
    """Read one cloud file by its extension (see `SUPPORTED_INPUTS`); ``columns`` is the
    column layout of a raw ``.bin`` file (see `afford.geometry.io.text.read_bin`)."""
    path = Path(path)
    reader = _READERS.get(path.suffix.lower())
    if reader is None:
        raise SceneReadError(
            path,
            f"unsupported input {path.suffix or '(no extension)'!r}; supported: {SUPPORTED_INPUTS}",
        )
    if not path.is_file():
        raise SceneReadError(path, "file not found")
    if reader is read_bin:
        return read_bin(path, columns=columns)
    if columns is not None:
        raise SceneReadError(
            path, f"columns apply to raw .bin files only; a {path.suffix} file names its own",
            field="columns",
        )  # fmt: skip
    return reader(path)


def _check_points(path: Path, points: np.ndarray, valid: np.ndarray, *, scale_given: bool) -> None:
    n, n_valid = points.shape[0], int(valid.sum())
    if n == 0:
        raise SceneReadError(path, "empty cloud: 0 points")
    if n_valid == 0:
        raise SceneReadError(path, f"no valid points: all {n} points are NaN / invalid")
    if n_valid < MIN_VALID_POINTS:
        raise SceneReadError(
            path,
            f"{n_valid} valid point{'s' if n_valid != 1 else ''} of {n}, need at least "
            f"{MIN_VALID_POINTS}",
        )
    # unscaled coordinates may be millimetres (the units check below says so): first only
    # refuse what is out of range even then, and keep the median norms from overflowing
    _check_range(path, points, limit=MAX_COORD_M if scale_given else MAX_COORD_M * 1000)
    idx = np.flatnonzero(valid)
    if idx.size > 200_000:  # robust statistics need no more than a regular subsample
        idx = idx[:: idx.size // 200_000]
    p = np.take(points, idx, axis=0)  # 4x faster than points[idx] on (N, 3) rows
    med = np.array([_median(p[:, k]) for k in range(3)])
    spread = _median(_row_norms(p - med))
    mag = _median(_row_norms(p))
    if not scale_given and (spread > _MM_SPREAD or mag > _MM_ABS):  # an explicit scale wins
        what = f"median distance from the median point {spread:.1f}"
        if spread <= _MM_SPREAD:
            what = f"median distance from the origin {mag:.1f}"
        raise UnitsError(
            path, f"coordinates look like millimetres ({what}; metres expected): pass "
            "--scale 0.001 (scale=0.001)" + ("" if spread > _MM_SPREAD else
            ", or --scale 1 if they are metres far from the origin"),
        )  # fmt: skip
    _check_range(path, points, limit=MAX_COORD_M)


def _median(values: np.ndarray) -> float:
    """``np.median`` of a 1-D float array, the same value: the middle order statistic(s) from
    ``np.partition`` (NaN when any value is NaN). ``np.median`` itself imports ``numpy.ma``
    (20 ms of a fresh process) to ask whether its input is a masked array."""
    n = values.size
    h = n // 2
    part = np.partition(values, [h - 1, h, n - 1] if n % 2 == 0 else [h, n - 1])
    if np.isnan(part[-1]):
        return float("nan")
    return float(part[h - 1 : h + 1].mean() if n % 2 == 0 else part[h])


def _row_norms(p: np.ndarray) -> np.ndarray:
    """(N,) Euclidean norms of an (N, 3) array, the bits of ``np.linalg.norm(p, axis=1)`` in a
    fifth of its time (numpy sums a length-3 axis row by row)."""
    x, y, z = p[:, 0], p[:, 1], p[:, 2]
    return np.sqrt(x * x + y * y + z * z)


def _check_range(path: Path, points: np.ndarray, *, limit: float) -> None:
    """Refuse a coordinate beyond ``limit`` (NaN rows are invalid points, not errors)."""
    with np.errstate(invalid="ignore"):
        big = np.abs(points) > limit
    if big.any():
        i, j = (int(k[0]) for k in np.nonzero(big))
        axis = "xyz"[j]
        raise SceneReadError(
            path,
            f"point {i}: {axis} = {points[i, j]:.4g} m is beyond +-{MAX_COORD_M:g} m, larger "
            "than any scene (corrupt data, or a wrong --scale)",
            field=axis,
        )


def _entry_columns(entry: dict[str, Any], mpath: Path, given: Any) -> Any:
    """The column layout of a manifest's file entry (``columns:``), else the one given."""
    if "columns" not in entry:
        return given
    return parse_columns(entry["columns"], path=mpath, field="files[].columns")


def _concat_clouds(paths: list[Path], columns: list[Any]) -> tuple[CloudData, list[dict[str, Any]]]:
    clouds = [read_cloud(p, columns=c) for p, c in zip(paths, columns, strict=True)]
    metas = [dict(c.meta, path=str(p), n_points=c.n_points) for c, p in
             zip(clouds, paths, strict=True)]  # fmt: skip
    if len(clouds) == 1:
        return clouds[0], metas
    points = np.concatenate([c.points for c in clouds])
    colors = None
    if all(c.colors is not None for c in clouds):
        colors = np.concatenate([c.colors for c in clouds])
    common = set(clouds[0].fields).intersection(*(c.fields for c in clouds[1:]))
    fields = {
        k: np.concatenate([c.fields[k] for c in clouds])
        for k in sorted(common)
        if len({c.fields[k].shape[1:] for c in clouds}) == 1
    }
    meta = dict(clouds[0].meta, organized=False)
    return CloudData(points=points, colors=colors, fields=fields, meta=meta), metas


def load_frames(path: str | Path, *, max_frames: int | None = None) -> RGBDFrames | None:
    """The RGB-D frames of a folder (``scene.yaml`` manifest or frame files), or None when the
    path holds a point cloud instead. Raises SceneReadError for a folder that holds neither."""
    path = Path(path)
    if not path.is_dir():
        return None
    if (path / "scene.yaml").is_file():
        man = load_manifest(path, max_frames=max_frames)
        if man["by_role"]("cloud") or not man["by_role"]("depth"):
            return None
        return frames_from_manifest(path, man).head(max_frames)
    return find_frames(path).head(max_frames)


def load_scene(
    path: str | Path,
    *,
    up: npt.ArrayLike | str | None = None,
    scale: float | None = None,
    max_frames: int | None = None,
    voxel_m: float | None = None,
    columns: str | Sequence[str] | None = None,
) -> Scene:
    """Load a scene from a cloud file, a manifest folder or a folder of RGB-D frames.

    Parameters
    ----------
    path : str or Path
        * a cloud file: ``.pcd``, ``.ply``, ``.xyz`` / ``.txt``, ``.npy``;
        * a folder with a ``scene.yaml`` manifest (``../shared/scenes`` format): its
          ``role: cloud`` files (several are concatenated in frame order: ``source["notes"]``
          says so), else its ``role: depth`` frames with the manifest's intrinsics and optional
          ``role: pose`` files;
        * a folder of RGB-D frames without a manifest (see `afford.geometry.io.rgbd.find_frames`).
    up : (3,) array, ``"auto"`` or None
        See `afford.geometry.up.resolve_up`; None uses the manifest, then camera poses, then an
        estimate.
    scale : float, optional
        Multiplies every coordinate (``0.001`` for a cloud in millimetres); applied before the
        units check.
    max_frames : int, optional
        Use at most this many frames (clouds or depth images) of a sequence.
    voxel_m : float, optional
        Voxel-filter fused RGB-D frames at this size (clouds are never filtered).
    columns : str or sequence of str, optional
        Column layout of raw ``.bin`` files (``"x,y,z,intensity"``; see
        `afford.geometry.io.text.read_bin`); a manifest's file entry may give its own
        (``columns:``), which wins. Other formats name their columns: giving it for one is
        an error.

    Returns
    -------
    Scene
        Points in file order (invalid ones kept as NaN rows), ``up`` and ``up_source``,
        ``source`` with ``path``, ``format``, ``n_points``, ``frame`` and ``notes``.

    Raises
    ------
    SceneReadError
        Missing file, unsupported input, corrupt or truncated data, empty / all-NaN / fewer
        than 3 valid points (one line naming the file, line and field).
    UnitsError
        Coordinates that look like millimetres (message names ``--scale``).
    """
    path = Path(path)
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise SceneReadError(path, f"scale must be a positive number, got {scale}")
    if max_frames is not None and max_frames < 1:
        raise SceneReadError(path, f"max_frames must be >= 1, got {max_frames}")
    if not path.exists():
        raise SceneReadError(path, f"no such file or folder; supported: {SUPPORTED_INPUTS}")

    notes: list[str] = []
    manifest_up = None
    frame = None
    rgbd: RGBDFrames | None = None
    cloud: CloudData | None = None
    cloud_cameras: npt.NDArray[np.float64] | None = None
    source: dict[str, Any] = {"path": str(path)}

    if path.is_dir():
        man = (
            load_manifest(path, max_frames=max_frames) if (path / "scene.yaml").is_file() else None
        )
        if man is not None:
            frame = man["frame"]
            source["manifest"] = str(man["path"])
            clouds = man["by_role"]("cloud")
            if clouds:
                sel = clouds[:max_frames] if max_frames else clouds
                paths = [path / f["path"] for f in sel]
                layouts = [_entry_columns(f, man["path"], columns) for f in sel]
                cloud, metas = _concat_clouds(paths, layouts)
                if len(paths) > 1:
                    notes.append(
                        f"{len(paths)} clouds concatenated in manifest order "
                        f"({', '.join(p.name for p in paths)}); each stays in its own frame "
                        "unless the manifest says they share one"
                    )
                source["files"] = metas
                cloud_cameras = manifest_camera_origins(path, man)
                key = paths[0].stem
                manifest_up = up_from_manifest(
                    man["doc"].get("up_direction"), key, fused=False, mpath=man["path"]
                )
            elif man["by_role"]("depth"):
                rgbd = frames_from_manifest(path, man).head(max_frames)
                manifest_up = up_from_manifest(
                    man["doc"].get("up_direction"),
                    None,
                    fused=rgbd.poses is not None,
                    mpath=man["path"],
                )
                if rgbd.poses is not None and manifest_up is not None:
                    blk = man["doc"].get("up_direction") or {}
                    if "vector_world" not in blk:
                        manifest_up = None  # a camera-frame vector does not apply to the world
            else:
                raise SceneReadError(
                    man["path"],
                    "manifest lists no role: cloud or role: depth file",
                    field="files",
                )
        else:
            try:
                rgbd = find_frames(path).head(max_frames)
            except SceneReadError as exc:
                if Path(exc.path) != path:  # about one of its files (a corrupt image...)
                    raise
                raise SceneReadError(
                    path, f"folder holds no scene ({exc.message}); supported: {SUPPORTED_INPUTS}"
                ) from None
    else:
        entry = manifest_entry(path)
        layout = columns
        if entry is not None and path.suffix.lower() == ".bin":
            layout = _entry_columns(entry[1], entry[0]["path"], columns)
        cloud = read_cloud(path, columns=layout)
        source["files"] = [dict(cloud.meta, path=str(path), n_points=cloud.n_points)]
        if entry is not None:  # a file of a manifest folder: take its frame and up from there
            man, _ = entry
            frame = man["frame"]
            source["manifest"] = str(man["path"])
            cloud_cameras = manifest_camera_origins(path.parent, man)
            manifest_up = up_from_manifest(
                man["doc"].get("up_direction"), path.stem, fused=False, mpath=man["path"]
            )

    if rgbd is not None:
        if rgbd.poses is None and len(rgbd) > 1:
            raise SceneReadError(
                path,
                f"{len(rgbd)} RGB-D frames without camera poses: register them first with "
                "`afford register` (or use max_frames=1 for one frame)",
            )
        scene = fuse_frames(
            rgbd, voxel_m=voxel_m, up=up, manifest_up=manifest_up,
            frame_name=frame if rgbd.poses is None else None,
        )  # fmt: skip
        points = scene.points
        valid = scene.valid
        colors, fields = scene.colors, {}
        camera_origins = scene.camera_origins
        source.update(scene.source)
        source["path"] = str(path)
        notes = [*scene.source.get("notes", []), *notes]
        up_result = (scene.up, scene.up_source, scene.source.get("up"))
        frame = scene.source.get("frame")
    else:
        assert cloud is not None
        points = cloud.points
        valid = finite_rows(points)
        colors, fields = cloud.colors, cloud.fields
        camera_origins = np.zeros((1, 3)) if cloud_cameras is None else cloud_cameras
        up_result = None
        source["format"] = cloud.meta.get("format")
        source["encoding"] = cloud.meta.get("encoding")
        if cloud.meta.get("organized"):
            source["width"], source["height"] = cloud.meta["width"], cloud.meta["height"]
            if frame is None:
                frame = "camera_optical"
                notes.append("frame assumed camera_optical (organized cloud)")

    if scale is not None and scale != 1.0:
        points = points * scale
        camera_origins = camera_origins * scale
        notes.append(f"coordinates multiplied by scale {scale}")
    _check_points(path, points, valid, scale_given=scale is not None)

    if up_result is not None:  # RGB-D: resolved by fuse_frames (a scale leaves directions as is)
        up_vec, up_source, up_info = up_result
    else:
        up_vec, up_source, up_info = resolve_up_info(
            points, valid, up=up, frame=frame, manifest_up=manifest_up
        )
    sensor_frame = bool(frame) and frame.startswith(("camera", "sensor", "fragment"))
    cameras_known = up_result is not None or cloud_cameras is not None or sensor_frame
    if not cameras_known:
        notes.append(
            f"frame {frame or 'unknown'}: no sensor position known; camera_origins is a "
            "placeholder (camera_origins_known false)"
        )
    source["camera_origins_known"] = cameras_known
    source["frame"] = frame
    source["n_points"] = int(points.shape[0])
    source["n_valid"] = int(valid.sum())
    source["up"] = up_info
    source["notes"] = notes
    return Scene(
        points=np.ascontiguousarray(points, dtype=np.float64),
        valid=valid,
        up=np.asarray(up_vec, dtype=np.float64),
        up_source=up_source,
        colors=colors,
        fields=dict(fields),
        camera_origins=camera_origins,
        source=source,
    )
