"""``scene.yaml`` manifests (the ``../shared/scenes`` format): files by role, up vector, RGB-D
intrinsics and depth format, camera origins of a cloud.

Every value is checked where it is read; a bad one raises `SceneReadError` naming the manifest
and the key (``field``), e.g. ``scene.yaml: up_direction.vector: ...``.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
import numpy.typing as npt

from ._errors import SceneReadError
from .camera import Intrinsics, check_camera_model, intrinsics_for_image, read_pose
from .images import read_depth_raw
from .rgbd import DEFAULT_DEPTH_SCALE_M, RGBDFrames

__all__ = [
    "frames_from_manifest",
    "load_manifest",
    "manifest_camera_origins",
    "manifest_entry",
    "up_from_manifest",
]


def _vector(mpath: Path, value: Any, field: str, *, n: int | None = 3) -> npt.NDArray[np.float64]:
    """A list of finite numbers from the manifest (``n`` of them, or triples when None)."""
    try:
        arr = np.asarray(value, dtype=np.float64)
        arr = arr.reshape(-1) if n is not None else arr.reshape(-1, 3)
    except (TypeError, ValueError):
        arr = np.zeros(0)
    if (n is not None and arr.shape != (n,)) or arr.size == 0 or not np.isfinite(arr).all():
        shape = "[x, y, z]" if n == 3 else f"{n} numbers" if n else "a list of [x, y, z] triples"
        raise SceneReadError(
            mpath, f"{field} must be {shape} of finite numbers, got {value!r}"[:200], field=field
        )
    return arr


def _number(mpath: Path, block: dict, key: str, field: str) -> float:
    """A finite number of the manifest (a YAML number or a numeric string)."""
    value = block[key]
    try:
        out = float(value) if not isinstance(value, bool) else float("nan")
    except (TypeError, ValueError, OverflowError):
        out = float("nan")
    if not np.isfinite(out):
        raise SceneReadError(
            mpath, f"{field} must be a finite number, got {value!r}"[:200], field=field
        )
    return out


def up_from_manifest(
    up_block: Any, key: str | None, fused: bool, mpath: Path
) -> npt.NDArray[np.float64] | None:
    """The manifest's up vector when its status is known / estimated, else None."""
    if not isinstance(up_block, dict):
        return None
    status = str(up_block.get("status", "")).lower()
    if not (status.startswith("known") or status.startswith("estimated")):
        return None
    field = "up_direction.vector_world"
    vec = up_block.get("vector_world") if fused else None
    if vec is None:
        vec, field = up_block.get("vector"), "up_direction.vector"
    if vec is None and key is not None and isinstance(up_block.get(key), dict):
        vec = up_block[key].get("vector")  # per-file vectors (3DMatch pair: src / ref)
        field = f"up_direction.{key}.vector"
    if vec is None:
        return None
    arr = _vector(mpath, vec, field)
    return arr if np.linalg.norm(arr) > 0 else None


def _parse_depth_scale(fmt: Any) -> float | None:
    if not isinstance(fmt, dict) or "depth_scale" not in fmt:
        return None
    try:
        scale = float(str(fmt["depth_scale"]).split()[0])
    except (ValueError, IndexError):
        return None
    return scale if np.isfinite(scale) and scale > 0 else None


def _parse_invalid(fmt: Any) -> tuple[int, ...] | None:
    if not isinstance(fmt, dict) or "invalid_values" not in fmt:
        return None
    tokens = str(fmt["invalid_values"]).replace(",", " ").replace("and", " ").split()
    try:
        return tuple(int(t) for t in tokens)
    except ValueError:
        return None


def _manifest_intrinsics(block: Any, mpath: Path) -> dict[str, float] | None:
    """fx, fy, cx, cy (and depth scale) from the manifest's intrinsics block, if it has them."""
    if not isinstance(block, dict):
        return None
    for sub in ("", "depth_ir", "depth"):
        cand = block.get(sub) if sub else block
        if isinstance(cand, dict) and all(k in cand for k in ("fx", "fy", "cx", "cy")):
            at = f"intrinsics.{sub + '.' if sub else ''}"
            out = {k: _number(mpath, cand, k, at + k) for k in ("fx", "fy", "cx", "cy")}
            check_camera_model(mpath, **out, field_prefix=at)
            for key in ("depth_scale_m_per_unit", "depth_scale_m"):
                if key in block:
                    out["depth_scale_m"] = _number(mpath, block, key, f"intrinsics.{key}")
                    if out["depth_scale_m"] <= 0:
                        raise SceneReadError(
                            mpath, f"intrinsics.{key} must be > 0", field=f"intrinsics.{key}"
                        )
            return out
    return None


def load_manifest(folder: Path, *, max_frames: int | None) -> dict[str, Any]:
    import yaml

    mpath = folder / "scene.yaml"
    loader = getattr(yaml, "CSafeLoader", yaml.SafeLoader)
    try:
        doc = yaml.load(mpath.read_text(encoding="utf-8"), Loader=loader)
    except yaml.MarkedYAMLError as exc:
        line = exc.problem_mark.line + 1 if exc.problem_mark is not None else None
        raise SceneReadError(mpath, f"invalid YAML: {exc.problem}", line=line) from None
    except UnicodeDecodeError as exc:
        raise SceneReadError(
            mpath, f"not UTF-8 text (byte {exc.start}: {exc.reason})", line=None
        ) from None
    except (OSError, yaml.YAMLError, RecursionError) as exc:
        raise SceneReadError(mpath, f"cannot read the manifest: {exc}"[:300]) from None
    if not isinstance(doc, dict):
        raise SceneReadError(mpath, "manifest must be a mapping")
    files = doc.get("files")
    if not isinstance(files, list) or not files:
        raise SceneReadError(mpath, "manifest has no files list", field="files")
    for i, f in enumerate(files):
        if isinstance(f, dict) and "role" in f:
            _check_entry(mpath, f, f"files[{i}]")

    def by_role(role: str) -> list[dict[str, Any]]:
        out = [f for f in files if isinstance(f, dict) and f.get("role") == role]
        return sorted(out, key=lambda f: f.get("frame") or 0)

    frame_block = doc.get("coordinate_frame")
    frame = frame_block.get("name") if isinstance(frame_block, dict) else None
    if frame is not None and not isinstance(frame, str):
        raise SceneReadError(
            mpath, f"coordinate_frame.name must be text, got {frame!r}"[:200],
            field="coordinate_frame.name",
        )  # fmt: skip
    return {"doc": doc, "path": mpath, "by_role": by_role, "frame": frame}


def _check_entry(mpath: Path, f: dict[str, Any], at: str) -> None:
    """A ``files[]`` entry with a role: ``path`` text, ``frame`` an integer, ``format`` a
    mapping or text (each optional but ``path``)."""
    path, frame, fmt = f.get("path"), f.get("frame"), f.get("format")
    if not isinstance(path, str) or not path.strip() or "\x00" in path:
        raise SceneReadError(
            mpath, f"{at} ({f.get('role')!r}) needs a path, got {path!r}"[:200], field=f"{at}.path"
        )
    if frame is not None and (not isinstance(frame, int) or isinstance(frame, bool)):
        raise SceneReadError(
            mpath, f"{at}.frame must be an integer, got {frame!r}"[:200], field=f"{at}.frame"
        )
    if fmt is not None and not isinstance(fmt, (dict, str)):
        raise SceneReadError(
            mpath, f"{at}.format must be a mapping, got {fmt!r}"[:200], field=f"{at}.format"
        )


def manifest_entry(path: Path) -> tuple[dict[str, Any], dict[str, Any]] | None:
    """The manifest of the file's folder and the file's entry, if the folder has one listing it."""
    folder = path.parent
    if not (folder / "scene.yaml").is_file():
        return None
    try:
        man = load_manifest(folder, max_frames=None)
    except SceneReadError:
        return None  # a broken manifest beside a readable file does not stop the file
    for f in man["by_role"]("cloud"):
        if (folder / f["path"]).resolve() == path.resolve():
            return man, f
    return None


def frames_from_manifest(folder: Path, man: dict[str, Any]) -> RGBDFrames:
    doc, by_role, mpath = man["doc"], man["by_role"], man["path"]
    depth = by_role("depth")
    notes: list[str] = []
    colour = {f.get("frame", 0): folder / f["path"] for f in by_role("color")}
    pose = {f.get("frame", 0): folder / f["path"] for f in by_role("pose")}
    keys = [f.get("frame", 0) for f in depth]
    depth_paths = tuple(folder / f["path"] for f in depth)
    for p in depth_paths:
        if not p.is_file():
            raise SceneReadError(p, "depth file listed in the manifest is missing")
    color_paths = tuple(colour.get(k) for k in keys) if colour else None
    fmt = depth[0].get("format") if isinstance(depth[0].get("format"), dict) else {}
    quirk = str(fmt.get("quirk", "")).lower()
    if color_paths is not None and "not" in quirk and "registered" in quirk:
        color_paths = None
        notes.append("colour not used: the manifest says depth and colour are not registered")
    poses = None
    if pose:
        missing = [folder / f["path"] for f, k in zip(depth, keys, strict=True) if k not in pose]
        if missing:
            raise SceneReadError(missing[0], "manifest lists poses, but none for this frame")
        poses = np.stack([read_pose(pose[k]) for k in keys])
    height, width = read_depth_raw(depth_paths[0]).shape
    intr = _manifest_intrinsics(doc.get("intrinsics"), mpath)
    scale = (intr or {}).get("depth_scale_m") or _parse_depth_scale(fmt)
    intr_file = None
    if intr is None:
        for f in by_role("intrinsics"):
            intr_file = folder / f["path"]
            intrinsics, file_scale = intrinsics_for_image(intr_file, width=width, height=height)
            scale = scale or file_scale
            break
        else:
            raise SceneReadError(
                mpath,
                "RGB-D scene without intrinsics: the manifest has no fx, fy, cx, cy and "
                "no role: intrinsics file",
                field="intrinsics",
            )
    else:
        intrinsics = Intrinsics(
            fx=intr["fx"], fy=intr["fy"], cx=intr["cx"], cy=intr["cy"], width=width, height=height
        )
    if scale is None:
        scale = DEFAULT_DEPTH_SCALE_M
        notes.append(f"depth scale not given: assumed {scale} m per unit")
    invalid = _parse_invalid(fmt) or (0,)
    source = {"path": str(folder), "manifest": str(mpath), "notes": notes}
    if intr_file is not None:
        source["intrinsics_file"] = str(intr_file)
    return RGBDFrames(
        depth_paths=depth_paths,
        color_paths=color_paths,
        poses=poses,
        intrinsics=intrinsics,
        depth_scale_m=float(scale),
        invalid_values=invalid,
        source=source,
    )


def manifest_camera_origins(folder: Path, man: dict[str, Any]) -> npt.NDArray[np.float64] | None:
    """Sensor positions of a manifest cloud: ``sensor.camera_origins_world``, else the
    translations of its ``role: pose`` files (camera-to-world), else None (sensor at the origin).
    """
    sensor = man["doc"].get("sensor") or {}
    listed = sensor.get("camera_origins_world") if isinstance(sensor, dict) else None
    if listed:
        return _vector(man["path"], listed, "sensor.camera_origins_world", n=None)
    poses = man["by_role"]("pose")
    if poses:
        return np.stack([read_pose(folder / f["path"])[:3, 3] for f in poses])
    return None
