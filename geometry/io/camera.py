"""Camera models and poses of RGB-D frames: the pinhole `Intrinsics`, the files that give them
(text matrix, JSON/YAML, OpenCV and PCL XML) and 4 x 4 pose files.

Every value is checked where it is read (finite, within sane pixel and metre ranges, the image
size it states against the frames'); a bad one raises `SceneReadError` naming the file and the
field.
"""

from __future__ import annotations

import json
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ._cloud import MAX_COORD_M
from ._errors import SceneReadError

__all__ = [
    "Intrinsics",
    "check_camera_model",
    "intrinsics_for_image",
    "read_intrinsics",
    "read_pose",
]


@dataclass(frozen=True, slots=True)
class Intrinsics:
    """Pinhole camera model of a depth camera (pixels; no distortion).

    Attributes
    ----------
    fx, fy : float
        Focal lengths, pixels.
    cx, cy : float
        Principal point, pixels (column, row).
    width, height : int
        Image size, pixels.
    """

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    @property
    def matrix(self) -> npt.NDArray[np.float64]:
        """The 3 x 3 camera matrix ``K``."""
        return np.array([[self.fx, 0.0, self.cx], [0.0, self.fy, self.cy], [0.0, 0.0, 1.0]])

    @classmethod
    def from_matrix(cls, K: npt.ArrayLike, width: int, height: int) -> Intrinsics:
        """Build from a 3 x 3 camera matrix ``K`` and the image size."""
        k = np.asarray(K, dtype=np.float64)
        if k.shape != (3, 3):
            raise ValueError(f"camera matrix must be 3 x 3, got shape {k.shape}")
        return cls(
            fx=float(k[0, 0]), fy=float(k[1, 1]), cx=float(k[0, 2]), cy=float(k[1, 2]),
            width=int(width), height=int(height),
        )  # fmt: skip


_XML_TAG = r"<{tag}>\s*([^<]+?)\s*</{tag}>"
_MAX_IMAGE_SIDE = 100_000  # pixels; a camera model claiming more is corrupt
_FOCAL_RANGE_PX = (1e-3, 1e6)


def _xml_value(text: str, tag: str) -> float | None:
    m = re.search(_XML_TAG.format(tag=tag), text)
    return float(m.group(1)) if m else None


def read_intrinsics(
    path: str | Path, *, width: int | None = None, height: int | None = None
) -> tuple[Intrinsics, float | None]:
    """Read a camera model file; returns the intrinsics and the depth scale if the file has one.

    Parameters
    ----------
    path : str or Path
        One of: a text 3 x 3 camera matrix (``camera-intrinsics.txt``, 7-Scenes) or four numbers
        ``fx fy cx cy``; JSON/YAML with ``fx fy cx cy`` (optional ``width height depth_scale``)
        or Open3D's ``intrinsic_matrix`` (column-major) + ``width``/``height``; an OpenCV
        FileStorage XML (``IR_intrinsic_params`` preferred for depth, as CAPE's
        ``calib_params.xml``); a PCL grabber XML (``<depth><focal_length_x>...``,
        ``z_multiplication_factor``).
    width, height : int, optional
        Image size when the file does not give it (taken from the depth images).
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8", errors="replace")
    except OSError as exc:
        raise SceneReadError(path, f"cannot read: {exc.strerror or exc}") from None
    suffix = path.suffix.lower()
    scale: float | None = None
    fx = fy = cx = cy = None
    try:
        if suffix in (".json", ".yaml", ".yml"):
            if suffix == ".json":
                doc = json.loads(text)
            else:
                import yaml

                try:
                    doc = yaml.safe_load(text)
                except yaml.YAMLError as exc:  # not a ValueError
                    mark = getattr(exc, "problem_mark", None)
                    raise SceneReadError(
                        path,
                        f"invalid YAML: {getattr(exc, 'problem', None) or exc}",
                        line=None if mark is None else mark.line + 1,
                    ) from None
            if not isinstance(doc, dict):
                raise SceneReadError(path, "intrinsics file must hold a mapping")
            if "intrinsic_matrix" in doc:
                k = np.asarray(doc["intrinsic_matrix"], dtype=np.float64).reshape(3, 3).T
                fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
            else:
                missing = [k for k in ("fx", "fy", "cx", "cy") if k not in doc]
                if missing:
                    raise SceneReadError(
                        path, f"intrinsics file lacks {', '.join(missing)}", field=missing[0]
                    )
                fx, fy, cx, cy = (float(doc[k]) for k in ("fx", "fy", "cx", "cy"))
            width = int(doc.get("width", width) or 0) or width
            height = int(doc.get("height", height) or 0) or height
            for key in ("depth_scale_m", "depth_scale_m_per_unit", "depth_scale"):
                if key in doc:
                    scale = float(doc[key])
                    break
        elif suffix == ".xml":
            if "focal_length_x" in text:  # PCL grabber
                block = re.search(r"<depth>(.*?)</depth>", text, re.S)
                body = block.group(1) if block else text
                fx, fy = _xml_value(body, "focal_length_x"), _xml_value(body, "focal_length_y")
                cx, cy = (
                    _xml_value(body, "principal_point_x"),
                    _xml_value(body, "principal_point_y"),
                )
                scale = _xml_value(body, "z_multiplication_factor")
            else:  # OpenCV FileStorage
                mats = dict(
                    re.findall(r"<(\w*intrinsic\w*)[^>]*>.*?<data>(.*?)</data>", text, re.S)
                )
                if not mats:
                    raise SceneReadError(path, "no *intrinsic* matrix in this XML file")
                name = next((k for k in mats if re.match(r"(ir|depth)", k, re.I)), next(iter(mats)))
                k = np.array(mats[name].split(), dtype=np.float64).reshape(3, 3)
                fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
        else:
            vals = np.array(text.replace(",", " ").split(), dtype=np.float64)
            if vals.size == 9:
                k = vals.reshape(3, 3)
                fx, fy, cx, cy = k[0, 0], k[1, 1], k[0, 2], k[1, 2]
            elif vals.size == 4:
                fx, fy, cx, cy = vals
            else:
                raise SceneReadError(
                    path, f"expected a 3 x 3 camera matrix or fx fy cx cy, got {vals.size} numbers"
                )
    except SceneReadError:
        raise
    except (ValueError, TypeError, KeyError, OverflowError, RecursionError) as exc:
        raise SceneReadError(path, f"cannot read the camera model: {exc}"[:300]) from None
    if None in (fx, fy, cx, cy):
        raise SceneReadError(path, "camera model lacks one of fx, fy, cx, cy")
    check_camera_model(path, fx=fx, fy=fy, cx=cx, cy=cy)
    if scale is not None and not (np.isfinite(scale) and scale > 0):
        raise SceneReadError(
            path, f"depth scale must be a number > 0, got {scale}", field="depth_scale"
        )
    if width is None or height is None:
        raise SceneReadError(path, "image size unknown: give width and height")
    for key, value in (("width", width), ("height", height)):
        if not 0 < value <= _MAX_IMAGE_SIDE:
            raise SceneReadError(
                path, f"image {key} must be 1 to {_MAX_IMAGE_SIDE} px, got {value}", field=key
            )
    return Intrinsics(float(fx), float(fy), float(cx), float(cy), int(width), int(height)), scale


def check_camera_model(path: Path, *, fx, fy, cx, cy, field_prefix: str = "") -> None:
    """Refuse a pinhole model out of any sane range (pixels): focal lengths
    `_FOCAL_RANGE_PX`, principal point within +-`_FOCAL_RANGE_PX[1]` (beyond, the rays
    overflow in the back-projection)."""
    lo, hi = _FOCAL_RANGE_PX
    for key, value in (("fx", fx), ("fy", fy), ("cx", cx), ("cy", cy)):
        ok = lo <= value <= hi if key in ("fx", "fy") else abs(value) <= hi
        if not ok:  # NaN fails both tests
            want = f"{lo:g} to {hi:g} px" if key in ("fx", "fy") else f"within +-{hi:g} px"
            raise SceneReadError(
                path,
                f"camera model {field_prefix}{key} = {value} is not {want} (fx={fx} fy={fy} "
                f"cx={cx} cy={cy})",
                field=field_prefix + key,
            )


def intrinsics_for_image(path: Path, *, width: int, height: int) -> tuple[Intrinsics, float | None]:
    """`read_intrinsics` for frames of ``width`` x ``height`` px: a camera model that states
    another size is refused (before anything is allocated for it)."""
    intrinsics, scale = read_intrinsics(path, width=width, height=height)
    if (intrinsics.width, intrinsics.height) != (width, height):
        raise SceneReadError(
            path,
            f"camera model is for {intrinsics.width} x {intrinsics.height} px, the depth images "
            f"are {width} x {height} px",
            field="width" if intrinsics.width != width else "height",
        )
    return intrinsics, scale


def read_pose(path: str | Path) -> npt.NDArray[np.float64]:
    """Read a 4 x 4 camera-to-world pose (whitespace text); rejects non-rigid or non-finite ones."""
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except (OSError, UnicodeDecodeError) as exc:
        raise SceneReadError(path, f"cannot read the pose: {exc}") from None
    rows = [ln.split("#", 1)[0].split() for ln in text.splitlines()]
    rows = [r for r in rows if r]
    if len(rows) != 4 or any(len(r) != 4 for r in rows):
        shape = " / ".join(str(len(r)) for r in rows) or "no"
        raise SceneReadError(
            path, f"a pose is a 4 x 4 matrix, got {len(rows)} rows of {shape} values"
        )
    try:
        T = np.array([[float(v) for v in r] for r in rows])
    except ValueError as exc:
        raise SceneReadError(path, f"cannot read the pose: {exc}") from None
    if not np.isfinite(T).all():
        raise SceneReadError(path, "pose has non-finite entries (tracking lost?)")
    if np.abs(T[:3, 3]).max() > MAX_COORD_M:
        raise SceneReadError(
            path,
            f"pose translation {T[:3, 3].tolist()} is beyond {MAX_COORD_M:g} m (corrupt pose?)",
        )
    R = T[:3, :3]
    # a rotation's entries lie in [-1, 1]: checked first, R^T R of 1e308s overflows
    if (
        np.abs(R).max() > 1.0 + 1e-3
        or np.abs(R.T @ R - np.eye(3)).max() > 1e-3
        or np.abs(T[3] - [0, 0, 0, 1]).max() > 1e-9
    ):
        raise SceneReadError(path, "pose is not a rigid transform (rotation not orthonormal)")
    return T
