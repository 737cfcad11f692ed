"""Depth and colour images of RGB-D frames: 16-bit PNG (Pillow), TIFF (tifffile), ``.npy``.

A corrupt image is an error naming the file, never a warning on the terminal: Pillow's
decompression-bomb warning and what tifffile logs about a damaged file are turned into
`SceneReadError` where the image is read.
"""

from __future__ import annotations

import warnings
from pathlib import Path

import numpy as np
import numpy.typing as npt

from ._cloud import MAX_COORD_M
from ._errors import SceneReadError

__all__ = ["read_color", "read_depth", "read_depth_raw"]


def _read_image_array(path: Path) -> np.ndarray:
    suffix = path.suffix.lower()
    try:
        if suffix in (".tif", ".tiff"):
            return _read_tiff(path)
        if suffix == ".npy":
            return np.load(path, allow_pickle=False)
        from PIL import Image

        with warnings.catch_warnings():  # a header claiming a huge image: refuse, don't warn
            warnings.simplefilter("error", Image.DecompressionBombWarning)
            with Image.open(path) as img:
                return np.asarray(img)
    except FileNotFoundError:
        raise SceneReadError(path, "file not found") from None
    except SceneReadError:
        raise
    except Exception as exc:  # PIL/tifffile raise many types for corrupt files
        raise SceneReadError(path, f"cannot read the image: {exc}") from None


def _read_tiff(path: Path) -> np.ndarray:
    """tifffile's read of the first page; what it logs about a corrupt file (it logs, then
    often reads on) is kept off the terminal and makes the file an error instead."""
    import logging  # with tifffile, which imports it too: a PNG or cloud scene needs neither

    import tifffile

    class _Records(logging.Handler):
        def __init__(self) -> None:
            super().__init__(logging.WARNING)
            self.messages: list[str] = []

        def emit(self, record: logging.LogRecord) -> None:
            self.messages.append(record.getMessage())

    log = logging.getLogger("tifffile")
    handler, propagate = _Records(), log.propagate
    log.addHandler(handler)
    log.propagate = False
    try:
        # the first page only: imread walks the whole page chain, and a damaged next-page
        # offset makes that chain endless (a mutant took minutes and gigabytes)
        with tifffile.TiffFile(path) as tif:
            arr = np.asarray(tif.pages[0].asarray())
    finally:
        log.removeHandler(handler)
        log.propagate = propagate
    if handler.messages:
        raise SceneReadError(path, f"corrupt TIFF: {handler.messages[0]}"[:300])
    return arr


#: The last depth image `read_depth_raw` decoded: (its file's bytes, the checked raw array).
#: Loading one RGB-D folder reads its first depth image three times (the command's frame probe,
#: `find_frames` inside `load_scene`, the back-projection): 0.03-0.05 s of PNG decoding each,
#: where comparing the file's bytes with the last ones takes well under a millisecond.
_LAST_DEPTH: list = [None, None]


def read_depth_raw(path: Path) -> np.ndarray:
    """The raw (H, W) values of a depth image, checked: one channel, 16-bit or float, not empty.
    A file whose bytes are those of the image read last is not decoded again (a copy of that
    decoding is returned: the decoders are deterministic, so the values are the same)."""
    path = Path(path)
    try:
        data = path.read_bytes()
    except OSError:
        data = None  # the read below raises the error naming the file
    if data is not None and _LAST_DEPTH[0] == data:
        return _LAST_DEPTH[1].copy()
    raw = _checked_depth(path, _read_image_array(path))
    _LAST_DEPTH[:] = [data, raw.copy()] if data is not None else [None, None]
    return raw


def _checked_depth(path: Path, raw: np.ndarray) -> np.ndarray:
    if raw.ndim == 3 and raw.shape[2] == 1:
        raw = raw[:, :, 0]
    if raw.ndim != 2 or raw.size == 0:
        raise SceneReadError(path, f"a depth image has one channel, this one has shape {raw.shape}")
    if raw.dtype == np.uint8:
        raise SceneReadError(path, "8-bit image: depth images are 16-bit (or float)")
    if raw.dtype.kind not in "uif":
        raise SceneReadError(path, f"depth image has dtype {raw.dtype}")
    return raw


def read_depth(
    path: str | Path, *, depth_scale_m: float, invalid_values: tuple[int, ...] = (0,)
) -> npt.NDArray[np.float32]:
    """Read a depth image in metres.

    Parameters
    ----------
    path : str or Path
        16-bit PNG (Pillow), TIFF (tifffile) or ``.npy``; one channel.
    depth_scale_m : float, > 0
        Metres per raw unit (0.001 for millimetres; TUM uses 1/5000). No default on purpose.
    invalid_values : tuple of int
        Raw values meaning "no measurement" (0, and 65535 for 7-Scenes).

    Returns
    -------
    (H, W) float32
        Depth in metres; NaN where the raw value is invalid, non-finite or not positive.
    """
    path = Path(path)
    if not 0 < depth_scale_m < MAX_COORD_M:
        raise SceneReadError(
            path, f"depth scale must be > 0 and < {MAX_COORD_M:g} m per unit, got {depth_scale_m}"
        )
    raw = read_depth_raw(path)
    invalid = ~np.isfinite(raw) if raw.dtype.kind == "f" else np.zeros(raw.shape, dtype=bool)
    if invalid_values:
        invalid |= np.isin(raw, np.asarray(invalid_values))
    with np.errstate(invalid="ignore", over="ignore"):  # NaN / huge values: checked just below
        depth = raw.astype(np.float32) * np.float32(depth_scale_m)
        invalid |= ~(depth > 0)
        far = ~invalid & (depth > MAX_COORD_M)
    if far.any():
        v, u = (int(k[0]) for k in np.nonzero(far))
        raise SceneReadError(
            path,
            f"pixel (row {v}, column {u}): depth {depth[v, u]:.4g} m is beyond {MAX_COORD_M:g} m "
            "(corrupt image, or a wrong depth scale)",
        )
    depth[invalid] = np.nan
    return depth


def read_color(path: str | Path) -> npt.NDArray[np.uint8]:
    """Read a colour image as (H, W, 3) uint8 RGB (grey repeated, alpha dropped, 16 bit scaled)."""
    path = Path(path)
    arr = _read_image_array(path)
    if arr.ndim == 2:
        arr = np.repeat(arr[:, :, None], 3, axis=2)
    if arr.ndim != 3 or arr.shape[2] not in (3, 4):
        raise SceneReadError(path, f"a colour image has 3 channels, this one has shape {arr.shape}")
    arr = arr[:, :, :3]
    if arr.dtype == np.uint16:
        arr = (arr >> 8).astype(np.uint8)
    elif arr.dtype.kind == "f":
        arr = np.clip(np.rint(arr * (255.0 if np.nanmax(arr) <= 1.0 else 1.0)), 0, 255)
    return np.ascontiguousarray(arr, dtype=np.uint8)
